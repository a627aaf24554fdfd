"""Preparation of a bed: random insertion and dissipative settling (filled in below)."""
from __future__ import annotations


def pour(scene, seed=0, **kwargs):
    raise NotImplementedError

"""Shared factories for the softdem tests (fixed seeds, small scenes)."""
import numpy as np
import pytest

import softdem

PAPER = dict(youngs_modulus=1e8, poisson_ratio=0.25, shear_modulus=None)
GLASS = dict(youngs_modulus=48e9, poisson_ratio=0.2, shear_modulus=None)


def open_box(L=0.2):
    return softdem.Box(L, L, L, periodic=(False, False, False))


def two_spheres(material, radius, density, v, gap=1e-7, offset=0.0, w=None, L=0.2):
    """Two equal spheres approaching head-on along x at relative speed v, no gravity."""
    scene = softdem.Scene(radius=[radius, radius], density=density, material=material,
                          box=open_box(L), gravity=0.0)
    c = L / 2
    x = [[c - radius - gap / 2, c, c], [c + radius + gap / 2, c + offset, c]]
    vv = [[v / 2, 0, 0], [-v / 2, 0, 0]]
    return scene, softdem.State.from_arrays(scene, x, vv, w)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)

"""Initial configurations for bulk scenes and benchmarks (not part of the public API)."""
from __future__ import annotations

import math

import numpy as np


def fcc_positions(n: int, lengths, radius: float):
    """n sphere centres on an FCC lattice filling a periodic box (the lattice of the smallest
    cube count holding n sites, scaled to the box, first n sites); raises if they would overlap."""
    k = 1
    while 4 * k ** 3 < n:
        k += 1
    base = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    cells = np.array([[i, j, l] for i in range(k) for j in range(k) for l in range(k)], float)
    sites = (cells[:, None, :] + base[None, :, :]).reshape(-1, 3) / k
    sites = sites[:n] + 0.25 / k
    x = sites * np.asarray(lengths, float)
    a = np.min(np.asarray(lengths)) / k
    if a / math.sqrt(2.0) < 2.0 * radius:
        raise ValueError(f"n = {n} spheres of radius {radius} do not fit an FCC lattice in {lengths}")
    return x


def maxwell_velocities(n: int, temperature_per_mass: float, seed=0):
    """Gaussian velocities of variance T/m per component, zero total momentum, rescaled so that
    <|v|^2>/3 is exactly T/m."""
    rng = np.random.default_rng(seed)
    v = rng.normal(0.0, math.sqrt(temperature_per_mass), size=(n, 3))
    v -= v.mean(axis=0)
    v *= math.sqrt(3.0 * temperature_per_mass / np.mean(np.sum(v * v, axis=1)))
    return v


def bulk_scene_state(n: int, packing: float, restitution=1.0, radius=0.5, density=6.0 / math.pi,
                     seed=0, tpm=1.0):
    """A cubic periodic box of n equal spheres at the given packing, no floor, no gravity."""
    from .config import Box, Scene, State
    d = 2.0 * radius
    vol = n * math.pi * d ** 3 / 6.0 / packing
    L = vol ** (1.0 / 3.0)
    scene = Scene(radius=np.full(n, radius), density=density, restitution=restitution,
                  box=Box(L, L, L, (True, True, True)), gravity=0.0, floor=None)
    x = fcc_positions(n, (L, L, L), radius)
    state = State.from_arrays(scene, x=x, v=maxwell_velocities(n, tpm, seed))
    return scene, state

"""Fixtures for the studies tests: a stepping object of the README protocol with an exact solution, for driver tests.

N independent unit-frequency harmonic oscillators in z advanced with a fixed step by the
exact rotation map (so a resumed run can be compared bit for bit); x and y fixed.
"""
from types import SimpleNamespace

import numpy as np
import pytest


class Oscillators:
    dt = 1e-3

    def __init__(self, z, vz, t=0.0, steps=0):
        self.z = np.array(z, float)
        self.vz = np.array(vz, float)
        self.t = float(t)
        self.steps = int(steps)
        self.advanced = 0

    def advance_to(self, t):
        c, s = np.cos(self.dt), np.sin(self.dt)
        while self.t + self.dt <= t + 1e-15:
            self.z, self.vz = c * self.z + s * self.vz, -s * self.z + c * self.vz
            self.steps += 1
            self.t = self.steps * self.dt
        return 0

    def sample(self):
        n = self.z.size
        x = np.column_stack([np.full(n, 0.04), np.full(n, 0.04), 0.5 + 0.1 * self.z])
        v = np.column_stack([np.zeros(n), np.zeros(n), 0.1 * self.vz])
        return SimpleNamespace(t=self.t, phase=(self.t / (2 * np.pi)) % 1.0, x=x, v=v,
                               m=np.ones(n), r=np.full(n, 0.006), dissipation=None,
                               dissipation_edges=None)

    @property
    def ledger(self):
        e = 0.5 * float(np.sum(self.z ** 2 + self.vz ** 2))
        return SimpleNamespace(to_dict=lambda: {"held": e, "steps": self.steps})

    def save(self, path):
        np.savez(path, z=self.z, vz=self.vz, t=self.t, steps=self.steps)

    @classmethod
    def load(cls, path):
        with np.load(path) as d:
            return cls(d["z"], d["vz"], float(d["t"]), int(d["steps"]))


@pytest.fixture
def oscillators():
    """The ``Oscillators`` class (a fixture, so that test modules need no package imports)."""
    return Oscillators

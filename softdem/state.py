"""The data of a softdem run at one instant: positions, velocities, spins, time and the
tangential contact history (DESIGN: "state").

Positions are in the lab frame with z measured from the floor's mean level; ids are the
row numbers of the arrays given to ``State.from_arrays`` (the Simulation reorders its
particles internally for speed and maps back).
"""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass

import numpy as np

__all__ = ["State"]


def _ro(a, dtype, shape):
    a = np.array(a, dtype=dtype).reshape(shape)
    a.setflags(write=False)
    return a



def _check_history(name, h):
    """A history row is a spring: S_t > 0 with its displacement, or nothing (all zero).  The
    kernel tells a contact that ended by S_t alone, so a displacement without a stiffness
    would never be cleared and would act at the next contact."""
    if not np.all(np.isfinite(h)):
        raise ValueError(f"State.{name} has non-finite values: allowed finite numbers")
    if np.any(h[:, 3] < 0.0):
        raise ValueError(f"State.{name}[:, 3] (S_t) has negative values: allowed S_t >= 0 [N/m]")
    loose = np.flatnonzero((h[:, 3] == 0.0) & np.any(h[:, :3] != 0.0, axis=1))
    if loose.size:
        raise ValueError(f"State.{name} row {int(loose[0])} has a displacement with S_t = 0: "
                         "allowed a displacement only with S_t > 0 [N/m] (or an all-zero row)")
    return h

@dataclass(frozen=True, eq=False)
class State:
    """Positions x (N, 3) [m], velocities v (N, 3) [m/s], angular velocities w (N, 3)
    [rad/s], time t [s], and the contact history.

    ``pairs`` (K, 2) int64 are particle ids (i < j) of contacts with history;
    ``pair_history`` (K, 4) holds for each the stored tangential displacement
    delta_t (3) [m] (of i relative to j, in the tangent plane) and the tangential stiffness
    S_t [N/m] at which it was stored; ``floor_history`` and ``lid_history`` (N, 4) the same
    for each particle's floor and lid contact.
    """

    x: np.ndarray
    v: np.ndarray
    w: np.ndarray
    t: float = 0.0
    pairs: np.ndarray = None
    pair_history: np.ndarray = None
    floor_history: np.ndarray = None
    lid_history: np.ndarray = None

    def __post_init__(self):
        x = np.asarray(self.x, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != 3:
            raise ValueError(f"State.x has shape {x.shape}: allowed (N, 3) positions [m]")
        n = x.shape[0]
        for name in ("x", "v", "w"):
            a = np.asarray(getattr(self, name), dtype=np.float64)
            if a.shape != (n, 3):
                raise ValueError(f"State.{name} has shape {a.shape}: allowed ({n}, 3)")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"State.{name} has non-finite values: allowed finite numbers")
            object.__setattr__(self, name, _ro(a, np.float64, (n, 3)))
        t = float(self.t)
        if not np.isfinite(t):
            raise ValueError(f"State.t = {self.t!r}: allowed a finite time [s]")
        object.__setattr__(self, "t", t)
        p = np.zeros((0, 2), np.int64) if self.pairs is None else self.pairs
        p = _ro(p, np.int64, (-1, 2))
        h = np.zeros((0, 4)) if self.pair_history is None else self.pair_history
        h = _ro(h, np.float64, (-1, 4))
        if h.shape[0] != p.shape[0]:
            raise ValueError(f"State.pair_history has {h.shape[0]} rows: allowed {p.shape[0]} "
                             "(one per row of State.pairs)")
        if p.size and (p.min() < 0 or p.max() >= n or np.any(p[:, 0] >= p[:, 1])):
            raise ValueError("State.pairs: allowed particle ids 0 <= i < j < N")
        object.__setattr__(self, "pairs", p)
        object.__setattr__(self, "pair_history", _check_history("pair_history", h))
        for name in ("floor_history", "lid_history"):
            a = getattr(self, name)
            a = np.zeros((n, 4)) if a is None else a
            object.__setattr__(self, name, _check_history(name, _ro(a, np.float64, (n, 4))))

    @property
    def n(self):
        return int(self.x.shape[0])

    @classmethod
    def from_arrays(cls, scene, x, v=None, w=None, t=0.0):
        """A state with no contact history.  ``v`` and ``w`` default to zero."""
        x = np.asarray(x, dtype=np.float64)
        n = scene.n
        if x.shape != (n, 3):
            raise ValueError(f"State.x has shape {x.shape}: allowed ({n}, 3) for this scene")
        v = np.zeros((n, 3)) if v is None else v
        w = np.zeros((n, 3)) if w is None else w
        return cls(x=x, v=v, w=w, t=t)

    def to_arrays(self, prefix="state_"):
        return {prefix + k: getattr(self, k) for k in
                ("x", "v", "w", "pairs", "pair_history", "floor_history", "lid_history")} | \
               {prefix + "t": np.float64(self.t)}

    @classmethod
    def from_arrays_dict(cls, d, prefix="state_"):
        return cls(x=d[prefix + "x"], v=d[prefix + "v"], w=d[prefix + "w"], t=float(d[prefix + "t"]),
                   pairs=d[prefix + "pairs"], pair_history=d[prefix + "pair_history"],
                   floor_history=d[prefix + "floor_history"], lid_history=d[prefix + "lid_history"])

    def save(self, path, **extra):
        """Write an ``.npz`` atomically (temporary file and rename).  ``extra`` arrays are
        stored alongside (e.g. the scene's radii)."""
        _atomic_savez(path, **self.to_arrays(), **extra)

    @classmethod
    def load(cls, path):
        """Read a state written by ``State.save`` (``allow_pickle=False``)."""
        with np.load(path, allow_pickle=False) as d:
            return cls.from_arrays_dict(d)


def _atomic_savez(path, **arrays):
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp.npz")
    os.close(fd)
    try:
        np.savez_compressed(tmp, **arrays)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise

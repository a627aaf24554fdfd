"""Inputs and outcomes of the kinetic solver: the bed (physics), the options (numerics),
the status values and named exceptions, and the collocation solution kept with a result."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from .closures import Closure

__all__ = ["Status", "KineticError", "NoSteadyStateError", "PlugError", "SolverError",
           "Bed", "Options", "Solution"]


class Status(IntEnum):
    """Outcome of :func:`solve` (``df.attrs["status"]``)."""

    CONVERGED = 0  #: a resolved fluid profile; post-solve checks passed
    PLUG = 1  #: the bed freezes: T collapses and eta reaches the jamming/closure limit
    NO_STEADY_STATE = 2  #: nothing dissipates (e = 1, elastic floor) or nothing drives
    MAX_NODES = 3  #: solve_bvp ran out of mesh nodes
    SINGULAR = 4  #: solve_bvp met a singular Jacobian
    BC_TOLERANCE = 5  #: solve_bvp could not meet the boundary-condition tolerance
    CHECK_FAILED = 6  #: converged, but a post-solve conservation check failed
    NOT_APPLICABLE = 7  #: the closure set does not apply to this bed (an ideal gas needing
    #: eta >= 1, or a two-temperature profile outside 0 < T_z/T < 3); the message says
    #: where and names the set to use instead


class KineticError(RuntimeError):
    """Base of the named outcomes, raised by :func:`raise_for_status` (or ``strict``)."""

    def __init__(self, message, status, attrs=None):
        super().__init__(message)
        self.status = status
        self.attrs = attrs or {}


class NoSteadyStateError(KineticError):
    """The inputs admit no fluidised steady state."""


class PlugError(KineticError):
    """The bed above a thin floor layer is a frozen plug the model cannot describe."""


class SolverError(KineticError):
    """The boundary-value solver failed; the message says what to change."""


# ------------------------------------------------------------------ inputs


@dataclass(frozen=True)
class Bed:
    """Physical inputs (SI).  Give ``N_A`` [m^-2] or ``N`` with ``Lx, Ly`` [m]."""

    d: float  # particle diameter [m]
    m: float  # particle mass [kg]
    e: float  # particle-particle restitution [-]
    A: float  # floor amplitude [m]
    f: float  # floor frequency [Hz]
    N_A: float  # particles per unit floor area [m^-2]
    e_w: float = 1.0  # floor restitution [-]
    g: float = 9.81  # gravity [m/s^2]

    @classmethod
    def from_inputs(cls, *, N=None, N_A=None, d, m, e, e_w=1.0, A, f, g=9.81,
                    Lx=None, Ly=None):
        for name, val in (("d", d), ("m", m), ("g", g)):
            _positive(name, val)
        for name, val in (("e", e), ("e_w", e_w)):
            _finite(name, val)
            if not 0.0 <= val <= 1.0:
                raise ValueError(f"{name}={val!r} must lie in [0, 1]")
        for name, val in (("A", A), ("f", f)):
            _finite(name, val)
            if val < 0:
                raise ValueError(f"{name}={val!r} must be >= 0")
        if N_A is not None:
            if N is not None:
                raise ValueError("give either N_A or N (with Lx, Ly), not both")
            _positive("N_A", N_A)
            na = float(N_A)
        else:
            if N is None:
                raise ValueError("N_A (particles per m^2) or N with Lx, Ly is required")
            _positive("N", N)
            if float(N) != math.floor(float(N)):
                raise ValueError(f"N={N!r} must be a whole number of particles")
            if Lx is None or Ly is None:
                raise ValueError("N needs the box sides Lx and Ly [m] (or give N_A)")
            _positive("Lx", Lx)
            _positive("Ly", Ly)
            na = float(N) / (float(Lx) * float(Ly))
        return cls(float(d), float(m), float(e), float(A), float(f), na, float(e_w),
                   float(g))

    @property
    def depth(self) -> float:
        """``N_A d^2`` [-], the number of particles above one d^2 of floor."""
        return self.N_A * self.d ** 2

    @property
    def V2(self) -> float:
        """Mean square floor velocity ``<V^2> = (A omega)^2 / 2`` [m^2/s^2]."""
        return 0.5 * (2.0 * math.pi * self.A * self.f) ** 2


def _finite(name, val):
    try:
        ok = math.isfinite(float(val))
    except (TypeError, ValueError):
        raise ValueError(f"{name}={val!r} must be a real number") from None
    if not ok:
        raise ValueError(f"{name}={val!r} must be finite")


def _positive(name, val):
    _finite(name, val)
    if not float(val) > 0:
        raise ValueError(f"{name}={val!r} must be > 0")


@dataclass(frozen=True)
class Options:
    """Numerical options.

    ``tol``: solve_bvp collocation tolerance; ``bc_tol`` its boundary tolerance;
    ``max_nodes``: node budget; ``delta``: the top cut, the fraction of particles left
    above the solved column (``S = -ln delta``); ``check_tol``: the relative tolerance of
    the post-solve conservation checks; ``continuation``: allow continuation in depth
    when a direct solve fails; ``t_collapse``: the plug is diagnosed where
    ``T < t_collapse * T(0)`` with ``eta >= eta_jam``.
    """

    tol: float = 1e-6
    bc_tol: float = 1e-9
    max_nodes: int = 20000
    delta: float = 1e-6
    check_tol: float = 1e-6
    continuation: bool = True
    t_collapse: float = 1e-3
    n_initial: int = 60

    def __post_init__(self):
        if not 0 < self.tol < 1:
            raise ValueError(f"tol={self.tol!r} must lie in (0, 1)")
        if not 0 < self.bc_tol < 1:
            raise ValueError(f"bc_tol={self.bc_tol!r} must lie in (0, 1)")
        if not (isinstance(self.max_nodes, (int, np.integer)) and self.max_nodes >= 10):
            raise ValueError(f"max_nodes={self.max_nodes!r} must be an integer >= 10")
        if not 0 < self.delta < 0.1:
            raise ValueError(f"delta={self.delta!r} must lie in (0, 0.1)")
        if not 0 < self.t_collapse < 1:
            raise ValueError(f"t_collapse={self.t_collapse!r} must lie in (0, 1)")
        if not self.n_initial >= 10:
            raise ValueError(f"n_initial={self.n_initial!r} must be >= 10")


@dataclass(frozen=True, eq=False)
class Solution:
    """The collocation solution behind a profile table (``attrs["solution"]``): mesh ``s``
    (= -ln(1 - x)), unknowns ``y`` (rows as in :meth:`kinetic.model._Model.rhs`: logit(eta /
    eta_max), the reduced flux v, z/d, and with ``anisotropy`` T_z/T and the reduced third
    moment) and their derivatives ``yp``, with the bed and closure, and solve_bvp's relative
    rms residual on each mesh interval ``rms`` (None if unknown).  Compares by identity, so
    that pandas can compare attrs."""

    s: np.ndarray
    y: np.ndarray
    yp: np.ndarray
    bed: Bed
    closure: Closure
    rms: np.ndarray | None = None

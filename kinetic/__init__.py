"""kinetic: the 1-D steady kinetic theory of a vertically vibrated granular bed.

The seed paper's section 2.2 (Liu, Wang & Zhang, Acta Phys. Sin. 63, 044502, 2014) with its
equations corrected (the corrections: :mod:`kinetic.closures`), as a ``scipy.integrate.solve_bvp`` problem in the
particle-fraction coordinate.  Stands alone: numpy, scipy and pandas only.

- :func:`solve` one bed -> profile table (``z, x, n, eta, T, P, J, gamma, q, q_T, q_n, T_z``;
  SI; ``q = J`` the heat flux, ``q_T = -kappa dT/dz`` and ``q_n = -mu dn/dz`` its parts) whose
  ``attrs`` say what happened: ``status`` (:class:`Status`: ``CONVERGED``, ``PLUG``,
  ``NO_STEADY_STATE``, ``MAX_NODES``, ``SINGULAR``, ``BC_TOLERANCE``, ``CHECK_FAILED``,
  ``NOT_APPLICABLE``),
  ``message``, ``residuals`` of the post-solve checks, ``nodes``, ``plug`` diagnosis, ...
- :func:`sweep` many drives (A, f), each started from the extrapolation of the previous two
  solutions.
- :func:`profile_at` a converged profile at any particle fraction, from the spline.
- :func:`raise_for_status` (or ``solve(..., strict=True)``): the named exceptions
  :class:`NoSteadyStateError`, :class:`PlugError`, :class:`SolverError`.
- closures (:mod:`kinetic.closures`): named sets ``paper``, ``dense``, ``torquato``, ``lun``,
  ``garzo_dufty`` (as published), ``garzo_dufty_knudsen`` (with two beyond-Navier-Stokes
  corrections), ``garzo_dufty_anisotropic`` (two temperatures) (:data:`CLOSURE_SETS`) and ``dilute``, ``boltzmann`` (Boltzmann limits,
  :data:`LIMIT_SETS`), or any :class:`Closure`; the Garzo-Dufty coefficients in
  :mod:`kinetic.garzo_dufty`.

>>> import kinetic
>>> df = kinetic.solve(N=1440, Lx=0.08, Ly=0.08, d=0.012, m=9.048e-4, e=0.25,
...                    A=1e-3, f=100.0, closure="dense")
>>> df.attrs["status"]            # doctest: +SKIP
<Status.PLUG: 1>
"""

from . import garzo_dufty
from .closures import (CLOSURE_SETS, LIMIT_SETS, Closure, DissipationModel, FloorFluxModel, G0Model,
                       PressureModel, TransportModel, conductivity, dissipation,
                       eta_from_pressure, floor_anisotropy, floor_flux_anisotropic,
                       floor_flux_exact, floor_flux_small, g0_carnahan_starling,
                       g0_lun_savage, g0_ma_ahmadi, g0_torquato, get_closure, knudsen_factor,
                       pressure)
from .solver import (COLUMNS, Bed, KineticError, NoSteadyStateError, Options, PlugError,
                     Solution, SolverError, Status, profile_at, raise_for_status, solve)
from .sweep import sweep

__all__ = [
    "solve", "sweep", "profile_at", "Status", "Options", "Bed", "Solution",
    "raise_for_status", "COLUMNS",
    "KineticError", "NoSteadyStateError", "PlugError", "SolverError",
    "Closure", "CLOSURE_SETS", "LIMIT_SETS", "get_closure", "G0Model", "PressureModel",
    "DissipationModel", "FloorFluxModel", "TransportModel", "garzo_dufty",
    "g0_carnahan_starling", "g0_lun_savage", "g0_torquato", "g0_ma_ahmadi", "pressure",
    "conductivity",
    "dissipation", "floor_flux_small", "floor_flux_exact", "floor_flux_anisotropic",
    "floor_anisotropy", "knudsen_factor", "eta_from_pressure",
]

"""kinetic: the 1-D steady kinetic theory of a vertically vibrated granular bed.

The seed paper's section 2.2 (Liu, Wang & Zhang, Acta Phys. Sin. 63, 044502, 2014) with its
equations corrected (``PAPER_NOTES.md``), as a ``scipy.integrate.solve_bvp`` problem.
Stands alone: numpy, scipy and pandas only.

>>> import kinetic
>>> df = kinetic.solve(N=1440, Lx=0.08, Ly=0.08, d=0.012, m=9.048e-4, e=0.25,
...                    A=1e-3, f=100.0, closure="dense")
>>> df.attrs["status"]            # doctest: +SKIP
<Status.PLUG: 1>
"""

from .closures import (CLOSURE_SETS, LIMIT_SETS, Closure, DissipationModel, FloorFluxModel, G0Model,
                       PressureModel, conductivity, dissipation, eta_from_pressure,
                       floor_flux_exact, floor_flux_small, g0_carnahan_starling,
                       g0_lun_savage, g0_torquato, get_closure, pressure)
from .solver import (COLUMNS, Bed, KineticError, NoSteadyStateError, Options, PlugError,
                     Solution, SolverError, Status, profile_at, raise_for_status, solve)
from .sweep import sweep

__all__ = [
    "solve", "sweep", "profile_at", "Status", "Options", "Bed", "Solution",
    "raise_for_status", "COLUMNS",
    "KineticError", "NoSteadyStateError", "PlugError", "SolverError",
    "Closure", "CLOSURE_SETS", "LIMIT_SETS", "get_closure", "G0Model", "PressureModel",
    "DissipationModel", "FloorFluxModel",
    "g0_carnahan_starling", "g0_lun_savage", "g0_torquato", "pressure", "conductivity",
    "dissipation", "floor_flux_small", "floor_flux_exact", "eta_from_pressure",
]

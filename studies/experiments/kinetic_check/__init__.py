"""Kinetic theory checked against event-driven hard spheres on shallow vibrated beds.

``ed_bed`` simulates exactly the smooth inelastic hard spheres with binary instantaneous
collisions that the kinetic theory of granular gases assumes, so where both apply their
difference is the theory's: its constitutive relations and its boundary conditions. This package
measures event-driven reference profiles (``run``, stored under ``studies/data/kinetic_check``)
and compares any closure set of ``kinetic.solve`` with them (``compare``).

The reference beds: :mod:`.cases`; their measurement and tables: :mod:`.measurement`; the
comparison's metrics and their standard errors: :mod:`.comparison` (:func:`compare`).
"""
from __future__ import annotations

import pandas as pd

from .cases import (AMPLITUDE, CASES, DEFAULT_DIR, FREQUENCY, FRICTION_CASES,  # noqa: F401
                    MASK_FRACTION, SEARCH_FRACTION, TC, Case, gas_state, reference_bed,
                    softdem_tangential_restitution)
from .comparison import _kinetic_on, compare, l2_error, profile_errors  # noqa: F401
from .measurement import (_moment_columns, integrated_autocorrelation_time,  # noqa: F401
                          load, measure, refresh_summary, run, temperature_minimum)

__all__ = ["Case", "CASES", "DEFAULT_DIR", "reference_bed", "gas_state", "measure", "run",
           "load", "compare", "profile_errors", "l2_error", "integrated_autocorrelation_time",
           "temperature_minimum", "refresh_summary", "softdem_tangential_restitution",
           "FRICTION_CASES", "main"]


def main(argv=None) -> int:
    """``python -m studies kinetic-check {measure [CASE ...], compare [CLOSURE ...]}``."""
    import argparse
    p = argparse.ArgumentParser(prog="python -m studies kinetic-check",
                                description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    m = sub.add_parser("measure", help="run ed_bed and store reference tables")
    m.add_argument("cases", nargs="*", help=f"case names (default all): {[c.name for c in CASES]}")
    m.add_argument("--out", default="studies_out/kinetic_check",
                   help="folder of the new tables (the shipped ones: %(default)s is not them)")
    m.add_argument("--tc", type=float, default=TC)
    m.add_argument("--transient", type=float, default=2.0)
    m.add_argument("--min-duration", type=float, default=20.0)
    m.add_argument("--max-duration", type=float, default=300.0)
    m.add_argument("--wall-limit", type=float, default=None)
    m.add_argument("--seed", type=int, default=0)
    c = sub.add_parser("compare", help="kinetic closures against the stored references")
    c.add_argument("closures", nargs="*", default=["lun", "paper", "dense"])
    c.add_argument("--tables", default=str(DEFAULT_DIR))
    a = p.parse_args(argv)
    if a.cmd == "measure":
        run(a.cases or None, a.out, tc=a.tc, transient=a.transient, min_duration=a.min_duration,
            max_duration=a.max_duration, wall_limit=a.wall_limit, seed=a.seed)
        return 0
    cols = ["case", "closure", "status", "err_T", "err_T_se", "err_n", "err_n_se", "z_Tmin_ed",
            "z_Tmin_kin", "dz_Tmin_d", "floor_ratio"]
    with pd.option_context("display.width", 200, "display.max_columns", 30,
                           "display.float_format", "{:.3g}".format):
        for cl in a.closures:
            print(compare(cl, a.tables)[cols])
    return 0

"""garzo_dufty (as published), garzo_dufty_knudsen and garzo_dufty_anisotropic against the event-driven hard-sphere
references of issue 15 (slow).

The references are ed_bed's profiles of the paper's spheres (d = 12 mm, rho = 1000, box
80 x 80 mm, A = 1 mm, f = 50 Hz, elastic frictionless floor, smooth spheres, 200-388 s of
statistics), stored by ``studies.kinetic_check`` in ``studies/data/kinetic_check`` (or the
folder named by ``KINETIC_ED_TABLES``); the test skips without them.  The error measure is
the issue's: the relative L2 difference of T(z) and n(z) over the heights where ED's n
exceeds 5% of its maximum, the kinetic z shifted up by one radius (ED's z are centres).
Tolerances are the issue's (T 10%, n 15%); "better than lun" allows 0.005, about the
group-bootstrap standard error of these errors (0.001-0.006).
"""

import math
import os
from pathlib import Path

import numpy as np
import pytest

import kinetic

ROOT = Path(__file__).resolve().parents[2]
TABLES = Path(os.environ.get("KINETIC_ED_TABLES", ROOT / "studies" / "data" / "kinetic_check"))
pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not (TABLES / "summary.csv").exists(),
                                 reason=f"no ED reference tables in {TABLES}")]

D, RHO, BOX, G = 0.012, 1000.0, 0.08, 9.81
M = RHO * math.pi / 6 * D ** 3
SE = 0.005


def _errors(case, closure):
    import pandas as pd

    s = pd.read_csv(TABLES / "summary.csv").set_index("case").loc[case]
    prof = pd.read_csv(TABLES / f"{case}.csv")
    df = kinetic.solve(N=int(s["N"]), Lx=BOX, Ly=BOX, d=D, m=M, e=float(s["e"]),
                       A=float(s["A"]), f=float(s["f"]), closure=closure)
    assert df.attrs["status"] is kinetic.Status.CONVERGED
    z, n, T = (prof[c].to_numpy() for c in ("z", "n", "T"))
    n = np.nan_to_num(n)
    mask = n > 0.05 * n.max()
    zk = df["z"].to_numpy() + D / 2
    nk = np.interp(z, zk, df["n"], right=0.0)
    Tk = np.interp(z, zk, df["T"])
    def rel(a, b):
        return float(np.sqrt(np.sum((a - b)[mask] ** 2) / np.sum(b[mask] ** 2)))

    return rel(Tk, T), rel(nk, n)


ASSERTED = ["e0.95_L1", "e0.95_L2", "e0.90_L1", "e0.90_L2", "e0.80_L1", "e0.80_L2"]
# measured on edref's final tables (relative L2 T / n): lun 0.025/0.096 0.035/0.072
# 0.066/0.134 0.076/0.112 0.096/0.162 0.174/0.178; garzo_dufty (as published) 0.065/0.097
# 0.048/0.070 0.141/0.136 0.098/0.110 0.348/0.169 0.240/0.179; garzo_dufty_knudsen
# 0.037/0.081 0.038/0.070 0.057/0.104 0.078/0.111 0.097/0.118 0.203/0.182 (its P_zz
# with the Grad-Enskog collisional part)
PURE_MISSES = {
    "e0.90_L1": "T 0.141: the Navier-Stokes mu heats the rarefied top (T ~ n^(-mu*/kappa*))",
    "e0.80_L1": "T 0.348, n 0.169: the Navier-Stokes mu heats the rarefied top",
    "e0.80_L2": "T 0.240, n 0.179: rarefied top, anisotropic bulk, wall contact layer",
}
KNUDSEN_MISSES = {
    "e0.80_L2": "T 0.203, n 0.182: bulk anisotropy (ED T_z/T 1.15-1.2, Grad gives 1.12), the "
                "hard-wall contact layer and mean-free-path gradients at the floor",
}
KNUDSEN_WORSE = {
    **KNUDSEN_MISSES,
    "e0.95_L1": "T 0.037 against lun's 0.025: ED's top is isothermal within 1%, the weighted "
                "mu still lifts T 3% above its minimum (5% above ED in the top), lun is 3% "
                "below ED there",
}


def _cases(misses):
    return [pytest.param(c, marks=pytest.mark.xfail(strict=True, reason=misses[c]))
            if c in misses else c for c in ASSERTED]


@pytest.mark.parametrize("case", _cases(PURE_MISSES))
def test_garzo_dufty_within_the_issue_tolerances(case):
    # the published theory: T within 10%, n within 15%
    eT, en = _errors(case, "garzo_dufty")
    assert eT < 0.10 and en < 0.15


@pytest.mark.parametrize("case", _cases({c: "T worse than lun's (the Navier-Stokes mu heats "
                                             "the rarefied top, which Fourier's law does not)"
                                         for c in ASSERTED}))
def test_garzo_dufty_better_than_lun(case):
    eT, en = _errors(case, "garzo_dufty")
    lT, ln = _errors(case, "lun")
    assert eT <= lT + SE and en <= ln + SE


@pytest.mark.parametrize("case", _cases(KNUDSEN_MISSES))
def test_garzo_dufty_knudsen_within_the_issue_tolerances(case):
    eT, en = _errors(case, "garzo_dufty_knudsen")
    assert eT < 0.10 and en < 0.15


@pytest.mark.parametrize("case", _cases(KNUDSEN_WORSE))
def test_garzo_dufty_knudsen_better_than_lun(case):
    eT, en = _errors(case, "garzo_dufty_knudsen")
    lT, ln = _errors(case, "lun")
    assert eT <= lT + SE and en <= ln + SE


# garzo_dufty_anisotropic (two temperatures, the collisional stress with Grad-Enskog's
# (3 + 2X)/5): 0.045/0.065 0.015/0.075 0.073/0.077 0.027/0.118 0.131/0.079 0.093/0.189
ANISO_MISSES = {
    "e0.80_L1": "T 0.131: the exobase-weighted mu still lifts T in the rarefied top, "
                "where ED is isothermal",
    "e0.80_L2": "n 0.189: ED's hard-wall contact layer (n 4.1-4.6e5 in the lowest 6 mm, a "
                "local theory below 3.5e5)",
}
ANISO_WORSE = {
    "e0.95_L1": "T 0.045 against lun's 0.025: the weighted mu flattens T (ED falls 8% over "
                "the bed)",
    "e0.90_L1": "T 0.073 against lun's 0.066 (0.007 > 0.005): the rarefied top (as above)",
    "e0.90_L2": "n 0.118 against lun's 0.112 (0.006 > 0.005): the floor's contact layer",
    "e0.80_L1": "T 0.131 against lun's 0.096: the rarefied top (as above)",
    "e0.80_L2": "n 0.189 against lun's 0.178: the floor's contact layer",
}


@pytest.mark.parametrize("case", _cases(ANISO_MISSES))
def test_garzo_dufty_anisotropic_within_the_issue_tolerances(case):
    eT, en = _errors(case, "garzo_dufty_anisotropic")
    assert eT < 0.10 and en < 0.15


@pytest.mark.parametrize("case", _cases(ANISO_WORSE))
def test_garzo_dufty_anisotropic_better_than_lun(case):
    eT, en = _errors(case, "garzo_dufty_anisotropic")
    lT, ln = _errors(case, "lun")
    assert eT <= lT + SE and en <= ln + SE

"""Sweeps of the kinetic model over many floor drives (A, f).

The model depends on A and f only through the floor velocity A omega (the paper's remark,
section 3.2): the floor flux of eq. 23 is a function of A omega, and nothing else sees A
or f.  So a sweep solves each distinct A f once, in increasing order, each solve starting
from the secant extrapolation in ln(A f) of the previous two drives' solutions
(continuation in driving strength with a first-order predictor), and cases sharing an A f
share the profile.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pandas as pd
from scipy.interpolate import CubicHermiteSpline

from .closures import get_closure
from .inputs import Solution
from .solver import COLUMNS, Bed, Options, solve

__all__ = ["sweep"]


def _predict(done, p):
    """The guess for the drive ``p = ln(A f)`` from the last converged solves ``done``:
    the last one, or, with two, their secant extrapolation in ``p`` on the last one's mesh
    (a first-order predictor: the guess then misses the solution by O(step^2), the floor
    condition included, so Newton converges within one solve_bvp iteration)."""
    if not done:
        return None
    p1, s1 = done[-1]
    if len(done) < 2 or s1.closure is not done[0][1].closure:
        return s1
    p0, s0 = done[0]
    spl = CubicHermiteSpline(s0.s, s0.y, s0.yp, axis=1)
    c = (p - p1) / (p1 - p0)
    y = s1.y + c * (s1.y - spl(s1.s))
    yp = s1.yp + c * (s1.yp - spl.derivative()(s1.s))
    return Solution(s1.s, y, yp, s1.bed, s1.closure, s1.rms)


def sweep(A, f, *, N=None, N_A=None, d, m, e, e_w=1.0, g=9.81, Lx=None, Ly=None,
          closure="paper", tol=1e-6, max_nodes=20000, delta=1e-6, options=None,
          rtol_af=1e-12) -> pd.DataFrame:
    """Solve the bed for every drive ``(A[i], f[i])`` (arrays broadcast together).

    Returns one long table: columns ``case``, ``A`` [m], ``f`` [Hz] and the profile columns
    of :func:`kinetic.solve`; ``attrs["summary"]`` is a DataFrame with one row per case
    (``A, f, Af, Gamma, status`` (the :class:`Status` name), ``success, nodes, T_floor, T_top, eta_min, eta_max,
    J_bottom, energy, mass, wall_time, shared_with, message``) and ``attrs["profiles"]``
    the per-case result tables (with their own attrs).  Drives whose ``A f`` agree to
    ``rtol_af`` share one solve.
    """
    t0 = time.perf_counter()
    A_arr, f_arr = np.broadcast_arrays(np.atleast_1d(np.asarray(A, float)),
                                       np.atleast_1d(np.asarray(f, float)))
    A_arr, f_arr = A_arr.ravel(), f_arr.ravel()
    if A_arr.size == 0:
        raise ValueError("A and f must hold at least one case")
    # validate everything once, before any work
    for a, ff in zip(A_arr, f_arr):
        Bed.from_inputs(N=N, N_A=N_A, d=d, m=m, e=e, e_w=e_w, A=a, f=ff, g=g, Lx=Lx, Ly=Ly)
    cl = get_closure(closure)
    opts = options if options is not None else Options(tol=tol, max_nodes=max_nodes,
                                                       delta=delta)
    common = dict(N=N, N_A=N_A, d=d, m=m, e=e, e_w=e_w, g=g, Lx=Lx, Ly=Ly, closure=cl,
                  options=opts)
    af = A_arr * f_arr
    order = np.argsort(af, kind="stable")
    results: list = [None] * af.size
    shared = np.full(af.size, -1)
    done = []  # (ln A f, Solution) of the last two converged solves
    last_i = None
    for i in order:
        if last_i is not None and abs(af[i] - af[last_i]) <= rtol_af * max(af[i], 1e-300):
            results[i] = results[last_i]
            shared[i] = last_i
            continue
        res = solve(A=A_arr[i], f=f_arr[i], guess=_predict(done, math.log(af[i])),
                    **common)
        sol = res.attrs.get("solution")
        if sol is not None:
            done = (done + [(math.log(af[i]), sol)])[-2:]
        results[i] = res
        last_i = i
    frames, rows = [], []
    for i, res in enumerate(results):
        fr = res.copy()
        fr.attrs = {}
        fr.insert(0, "f", f_arr[i])
        fr.insert(0, "A", A_arr[i])
        fr.insert(0, "case", i)
        frames.append(fr)
        at = res.attrs
        rr = at.get("residuals", {})
        rows.append({
            "case": i, "A": A_arr[i], "f": f_arr[i], "Af": af[i],
            "Gamma": (2 * np.pi * f_arr[i]) ** 2 * A_arr[i] / g,
            "status": at["status"].name, "success": at["success"], "nodes": at["nodes"],
            "T_floor": at.get("T_floor", np.nan), "T_top": at.get("T_top", np.nan),
            "eta_min": at.get("eta_min", np.nan), "eta_max": at.get("eta_max", np.nan),
            "J_bottom": at.get("J_bottom", np.nan), "energy": rr.get("energy", np.nan),
            "mass": rr.get("mass", np.nan), "wall_time": at.get("wall_time", 0.0)
            if shared[i] < 0 else 0.0, "shared_with": int(shared[i]),
            "message": at["message"],
        })
    long = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(
        columns=["case", "A", "f"] + COLUMNS)
    long.attrs = {"summary": pd.DataFrame(rows), "profiles": results,
                  "closure": cl.to_dict(), "wall_time": time.perf_counter() - t0}
    return long

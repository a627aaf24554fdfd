"""Steady 1-D kinetic theory of the vibrated bed as a boundary-value problem.

The model (paper section 2.2, corrected as :mod:`kinetic.closures` says; with the
Garzo-Dufty closures the heat flux has its density-gradient term)::

    dP/dz = -m g n,            integral of n dz = N_A = N / (Lx Ly)
    dJ/dz = -gamma(n, T),      J = -k(n, T) dT/dz - mu(n, T) dn/dz
    J(0) = J_floor(T(0), P(0)),  J(top) = 0

``P`` is the vertical stress the weight balances (``P_zz``, with the closure's normal-stress
excess when it has one), ``P = n T Z(eta)``.

Coordinates.  With ``x = N(z)/N_A`` (the fraction of particles below a level) hydrostatics
and mass integrate exactly, ``P = m g N_A (1 - x)``.  We use its logarithmic stretch
``s = -ln(1 - x)`` on ``[0, S]``, ``S = -ln(delta)``: in ``s`` the free top is a regular
point where the profile relaxes to the barometric one and ``z(s)`` grows linearly (it is
log-singular in ``x``), so ``z`` is solved for together with the rest, and the
conservation checks after solving are genuine integrals over ``z``.

Unknowns, why they are chosen and the first-order system: :class:`kinetic.model._Model`;
with the closure option ``anisotropy`` two more, the anisotropy ``T_z / T`` and the traceless
third moment, whose conditions are ``m3 = (4/5) q`` at the floor (the floor keeps the
horizontal velocities) and ``m3 = 0`` at the cut (:class:`kinetic.model._AnisotropicModel`).

The upper condition.  ``J -> 0`` as ``x -> 1`` is the exact energy balance of the column
above (it holds only the dissipation of a vanishing number of particles), so it is imposed
at the cut ``x = 1 - delta`` and the profile is independent of ``delta`` (tested).  With the
published Navier-Stokes ``mu`` (``garzo_dufty``) the two parts of ``q`` then cancel in the
dilute top and ``T ~ n^(-mu*/kappa*)`` rises without bound there, the linear rise with height
that Brey & Ruiz-Montero (Europhys. Lett. 66, 805 (2004)) found, who placed the upper
condition where the hydrodynamic description stops.  ``garzo_dufty_knudsen`` puts that
physics into the constitutive law instead: ``mu`` is weighted by the probability
``1 - exp(-1/Kn)`` of a collision within a barometric height
(:func:`kinetic.closures.knudsen_factor`), so that above the exobase (``Kn = 1``) the gas
tends to the collisionless isothermal atmosphere, an exact steady state, and no cut-off
height has to be chosen.

Initial guesses and continuation: :func:`_solve_core`.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pandas as pd
from scipy.integrate import solve_bvp
from scipy.interpolate import CubicHermiteSpline

from .closures import FloorFluxModel, PressureModel, get_closure
from .inputs import (Bed, KineticError, NoSteadyStateError, Options, PlugError, Solution,
                     SolverError, Status)
from .model import _Model, make_model

__all__ = ["Status", "Bed", "Options", "Solution", "solve", "profile_at", "raise_for_status",
           "KineticError", "NoSteadyStateError", "PlugError", "SolverError", "COLUMNS"]

COLUMNS = ["z", "x", "n", "eta", "T", "P", "J", "gamma", "q", "q_T", "q_n", "T_z"]


# ------------------------------------------------------------------ solving


def _initial_mesh(S, n, floor_share=1.0 / 3.0):
    a = np.geomspace(1e-4, 1.0, int(n * floor_share))
    b = np.linspace(0.0, S, n - n // 3)
    return np.unique(np.concatenate((a, b, [0.0, S])))


def _remesh(sol, n):
    """A mesh of about n nodes equidistributing the arc length of the solution (each
    component scaled by its range) plus a uniform part, with the solution on it.  solve_bvp
    never removes nodes, so continuation would otherwise accumulate them.  ``sol`` is a
    solve_bvp result or a :class:`Solution`."""
    s = sol.x if hasattr(sol, "x") else sol.s
    y, yp = sol.y, sol.yp
    if len(s) <= n:
        return s, y
    rng = np.ptp(y, axis=1) + 1e-30
    mon = 1.0 / (s[-1] - s[0]) + np.sqrt(np.sum((yp / rng[:, None]) ** 2, axis=0))
    cum = np.concatenate(([0.0], np.cumsum(0.5 * (mon[1:] + mon[:-1]) * np.diff(s))))
    snew = np.interp(np.linspace(0.0, cum[-1], n), cum, s)
    snew = np.unique(np.concatenate((snew, [s[0], s[-1]])))
    return snew, CubicHermiteSpline(s, y, yp, axis=1)(snew)


def _remesh_residual(sol, tol, target=0.5, grow=2.0):
    """A mesh on which the collocation residual of ``sol`` (a :class:`Solution` with its
    ``rms``) would be about ``target * tol`` everywhere, with the solution on it.
    solve_bvp's residual is that of the derivative of its fourth-order cubic, so it falls
    like ``h^3`` (tested): interval ``i`` asks for the step ``h_i (target tol / r_i)^(1/3)``,
    grown at most ``grow``-fold per remesh, since a tiny residual is also rounding noise.
    A neighbouring bed then converges on this mesh in one solve_bvp iteration instead of
    several rounds of interval bisection, and the node count follows the solution instead
    of growing along a sweep (solve_bvp never removes nodes)."""
    s = sol.s
    r = np.where(np.isfinite(sol.rms), np.maximum(sol.rms, 1e-300), tol)  # NaN: as at tol
    fac = np.minimum(np.cbrt(target * tol / r), grow)
    cum = np.concatenate(([0.0], np.cumsum(1.0 / fac)))
    n = max(int(math.ceil(cum[-1])), 2)
    snew = np.interp(np.linspace(0.0, cum[-1], n + 1), cum, s)
    snew[0], snew[-1] = s[0], s[-1]
    snew = np.unique(snew)
    return snew, CubicHermiteSpline(s, sol.y, sol.yp, axis=1)(snew)


def _bvp(model, s, y, opts):
    """solve_bvp on unscaled y (rows as in the model's rhs); the solver sees the flux rows
    (``model.scaled``) divided by wref."""
    wmax = float(np.max(np.abs(y[1])))
    model.wref = wref = min(1.0, wmax) if wmax > 1e-8 else 1.0
    ys = y.copy()
    rows = list(model.scaled)
    ys[rows] /= wref
    with np.errstate(all="ignore"):
        sol = solve_bvp(model.rhs, model.bc, s, ys, fun_jac=model.rhs_jac, tol=opts.tol,
                        bc_tol=opts.bc_tol, max_nodes=opts.max_nodes)
    sol.y[rows] *= wref
    sol.yp[rows] *= wref
    sol.sol.c[..., rows] *= wref  # PPoly coefficients: (4, intervals, components)
    return sol


def _solve_core(bed, cl, opts, guess=None):
    """Solve one bed.  Returns (model, sol, info); sol may be unconverged.

    Initial guesses: the isothermal profile whose dissipation balances the floor input, or,
    when its "optical depth" (the integral of the local conduction-dissipation decay rate of
    T) exceeds 5, a quasi-steady plug-type profile; the other one if the first fails; then
    continuation in depth (N_A d^2) from a shallow bed.  ``solve(..., guess=previous)`` and
    ``sweep`` start from a neighbouring solution instead, on a mesh built from its collocation
    residuals (:func:`_remesh_residual`), so that a neighbour usually converges in one
    solve_bvp iteration.
    """
    S = -math.log(opts.delta)
    model = make_model(bed, cl)
    info = {"continuation_steps": 0, "attempts": 0, "guess": "isothermal"}
    if guess is not None:
        gsol = guess
        if abs(gsol.s[-1] - S) < 1e-12:
            s, gy = (_remesh_residual(gsol, opts.tol) if gsol.rms is not None
                     else _remesh(gsol, 4 * opts.n_initial))
            same = gsol.bed.depth == bed.depth and gsol.closure == cl
            other = make_model(gsol.bed, gsol.closure)
            y = gy if same else model.map_guess(other, s, gy)
            sol = _bvp(model, s, y, opts)
            info["attempts"] += 1
            info["guess"] = "previous solution"
            if sol.status == 0:
                return model, sol, info
    s = _initial_mesh(S, opts.n_initial, model.floor_mesh_share)
    y_iso = model.guess(s)
    # optical depth of the isothermal guess: how many e-folds T would lose at the local
    # conduction-dissipation rate; a deep one means a plug-type profile
    tau = float(np.trapezoid(model.w_local(s, y_iso[0]), s))
    info["optical_depth"] = tau
    order = ["quasi-steady", "isothermal"] if tau > 5.0 else ["isothermal", "quasi-steady"]
    sol = None
    for name in order:
        y = y_iso if name == "isothermal" else model.guess_quasi_steady(s)
        if y is None or not np.all(np.isfinite(y)):
            continue
        trial = _bvp(model, s, y, opts)
        info["attempts"] += 1
        if sol is None or trial.status == 0:
            sol = trial
            info["guess"] = name
        if trial.status == 0:
            return model, sol, info
    if not opts.continuation:
        return model, sol, info
    # continuation in depth, from a shallow bed (nearly isothermal) to the target
    target = model.Nh
    start = min(0.25 * target, 0.5)
    nstep = max(2, int(math.ceil(math.log(target / start) / math.log(1.5))))
    depths = np.geomspace(start, target, nstep + 1)
    cur = make_model(bed, cl, depth=depths[0])
    sc = _bvp(cur, s, cur.guess(s), opts)
    info["attempts"] += 1
    if sc.status != 0:
        return model, sol, info
    info["guess"] = "continuation in depth"
    for dep in depths[1:]:
        for trial in (dep, None):
            step_to = dep if trial is not None else math.sqrt(cur.Nh * dep)
            nxt = make_model(bed, cl, depth=step_to)
            sm, ym = _remesh(sc, 4 * opts.n_initial)
            sn = _bvp(nxt, sm, nxt.map_guess(cur, sm, ym), opts)
            info["attempts"] += 1
            if sn.status == 0:
                break
        if sn.status != 0:
            info["continuation_failed_at_depth"] = float(step_to)
            return nxt, sn, info
        cur, sc = nxt, sn
        info["continuation_steps"] += 1
        if cur.Nh < dep:  # took a half step: finish this one
            nxt = make_model(bed, cl, depth=dep)
            sm, ym = _remesh(sc, 4 * opts.n_initial)
            sn = _bvp(nxt, sm, nxt.map_guess(cur, sm, ym), opts)
            info["attempts"] += 1
            if sn.status != 0:
                info["continuation_failed_at_depth"] = float(dep)
                return nxt, sn, info
            cur, sc = nxt, sn
            info["continuation_steps"] += 1
    return cur, sc, info


# ------------------------------------------------------------------ checks and table

_GL_X, _GL_W = np.polynomial.legendre.leggauss(5)


def _integrals(model, sol):
    """Integral over z of n and gamma (dimensionless), by 5-point Gauss-Legendre on every
    mesh interval of the collocation spline, with dzeta from the spline's derivative."""
    s = sol.x
    a, b = s[:-1], s[1:]
    half = 0.5 * (b - a)
    pts = (0.5 * (a + b))[:, None] + half[:, None] * _GL_X[None, :]
    wts = half[:, None] * _GL_W[None, :]
    pts, wts = pts.ravel(), wts.ravel()
    y = sol.sol(pts)
    dz = sol.sol(pts, 1)[2]
    eta, eps, T, h, kt, ghk, D, lk, cm = model.local_y(pts, y)
    gam = ghk * kt * T ** 1.5 / (h * h)
    nh = (6.0 / math.pi) * eta
    return float(np.sum(wts * nh * dz)), float(np.sum(wts * gam * dz))


def _checks(model, sol, opts):
    S = sol.x[-1]
    mass, diss = _integrals(model, sol)
    J = model.flux(sol.x, sol.y)
    y0 = sol.y[:, 0]
    jb = model.floor_flux_y(y0)
    above = model.Nh * math.exp(-S)  # particles above the cut: P(cut) / (m g)
    # relative to the floor flux, or to its gross gain when gain and loss cancel (e = 1)
    ref = max(abs(jb), abs(model.floor_flux_y(y0, e_w=1.0)))
    return {
        "energy": abs(diss - (J[0] - J[-1])) / ref,  # int gamma dz vs J(0) - J(top)
        "energy_floor": abs(diss - jb) / ref,  # int gamma dz vs J_bottom(T0)
        "mass": abs(mass + above - model.Nh) / model.Nh,  # int n dz (+ above cut) vs N_A
        "bc_floor": abs(J[0] - jb) / ref,
        "bc_top": abs(J[-1]) / ref,
        "collocation": float(np.max(sol.rms_residuals)) if sol.rms_residuals is not None
        else float("nan"),
        "finite": bool(np.all(np.isfinite(sol.y))),
    }


def _plug(model, s, eta, T, z, opts):
    """Diagnose the plug: T collapsed and eta at the jamming (or the closure's) limit."""
    cl = model.cl
    lim = min(cl.eta_jam, cl.eta_max)
    thr = lim * (1.0 - 1e-3)
    Tmax = float(np.max(T))
    jam = eta >= thr
    cold = T <= opts.t_collapse * Tmax
    both = jam & cold
    if not np.any(both):
        return None
    i_jam = int(np.argmax(jam))
    i_cold = int(np.argmax(cold))
    i_plug = int(np.argmax(both))
    x = -np.expm1(-s)
    # e-folding length of T inside the plug (from its base to where T < 1e-12 T_max)
    sel = both & (T > 1e-12 * Tmax)
    if np.count_nonzero(sel) >= 3:
        zz, lt = z[sel], np.log(T[sel])
        decay = float(-(zz[-1] - zz[0]) / (lt[-1] - lt[0])) if lt[-1] < lt[0] else np.inf
    else:
        decay = float("nan")
    return {
        "z_jam": float(z[i_jam]),  # lowest level where eta reaches the limit [m]
        "x_jam": float(x[i_jam]),
        "z_collapse": float(z[i_cold]),  # lowest level where T < t_collapse * T_max [m]
        "x_collapse": float(x[i_cold]),
        "z_plug": float(z[i_plug]),  # base of the plug: jammed and cold [m]
        "frozen_fraction": float(1.0 - x[i_plug]),  # fraction of the particles above it
        "T_ratio": float(np.min(T) / Tmax),
        "decay_length": decay,  # e-folding length of T in the plug [m]
        "eta_max": float(np.max(eta)),
        "eta_limit": float(lim),
        "closure_eta_max": float(cl.eta_max),
    }


def _table(model, sol, bed):
    return _frame(model, sol.x, sol.y, bed)


def _frame(model, s, y, bed):
    d, m, g = bed.d, bed.m, bed.g
    eta, eps, T, h, kt, ghk, D, lk, cm = model.local_y(s, y)
    Js = m * g ** 1.5 * d ** -1.5
    J, qT, qn = model.flux_parts(s, y)
    gam = ghk * kt * T ** 1.5 / (h * h)
    df = pd.DataFrame({
        "z": y[2] * d,
        "x": -np.expm1(-s),
        "n": (6.0 / math.pi) * eta / d ** 3,
        "eta": eta,
        "T": T * m * g * d,
        "P": model.Nh * np.exp(-s) * m * g / d ** 2,
        "J": J * Js,
        "gamma": gam * Js / d,
        "q": J * Js,
        "q_T": qT * Js,
        "q_n": qn * Js,
        "T_z": model.vertical_temperature_ratio(s, y) * T * m * g * d,
    })
    return df


def _advice(status, opts):
    if status is Status.MAX_NODES:
        return (f"raise max_nodes (now {opts.max_nodes}) or loosen tol (now {opts.tol:g}); "
                "or pass a nearby solution as guess=")
    if status is Status.SINGULAR:
        return ("the collocation Jacobian is singular: try a nearby solution as guess=, "
                "a smaller delta, or another closure set")
    if status is Status.BC_TOLERANCE:
        return f"loosen bc_tol (now {opts.bc_tol:g}) or tighten tol"
    return ""


def _empty(attrs):
    df = pd.DataFrame({c: np.zeros(0) for c in COLUMNS})
    df.attrs.update(attrs)
    return df


def solve(*, N=None, N_A=None, d, m, e, e_w=1.0, A, f, g=9.81, Lx=None, Ly=None,
          closure="paper", tol=1e-6, max_nodes=20000, delta=1e-6, options=None,
          guess=None, strict=False) -> pd.DataFrame:
    """Steady kinetic-theory profile of a vibrated bed.

    Parameters (SI): ``N_A`` particles per floor area [m^-2], or ``N`` with the box sides
    ``Lx, Ly`` [m]; ``d`` diameter [m]; ``m`` mass [kg]; ``e`` particle restitution,
    ``e_w`` floor restitution [-]; floor ``s(t) = A sin(2 pi f t)``, ``A`` [m], ``f`` [Hz];
    ``g`` [m/s^2].  ``closure``: a set name of :data:`kinetic.CLOSURE_SETS` or a
    :class:`kinetic.Closure`.  Numerics: ``tol``, ``max_nodes``, ``delta`` (or a full
    :class:`Options` as ``options``, which then wins).  ``guess``: a previous result of
    :func:`solve` (its ``attrs["solution"]``) to start from.  ``strict``: raise the named
    exception (:func:`raise_for_status`) unless the status is ``CONVERGED``.

    Returns the profile table (one row per collocation node, from the floor up) with
    columns ``z`` [m], ``x`` (fraction of particles below), ``n`` [m^-3], ``eta``, ``T``
    [J], ``P`` [Pa] (the vertical stress), ``J`` [W/m^2] (the upward energy flux),
    ``gamma`` [W/m^3], ``q`` [W/m^2] (the heat flux, equal to ``J``) and its two parts
    ``q_T = -kappa dT/dz`` and ``q_n = -mu dn/dz`` (0 for the Fourier-law sets; with
    ``anisotropy`` ``q_T`` is the whole temperature-driven part), ``T_z`` [J] (the vertical
    temperature: ``T`` for isotropic sets, ``(1 + a) T`` with the normal stress, solved with
    ``anisotropy``), and
    ``attrs``: ``status``
    (:class:`Status`), ``success``, ``message``, ``converged`` (solve_bvp converged),
    ``residuals`` (post-solve checks, relative), ``nodes``, ``closure``, ``inputs``,
    ``options``, ``plug`` (diagnosis or None), ``T_floor``, ``T_top``, ``J_bottom``,
    ``eta_min``, ``eta_max``, ``z_top``, ``nu0`` (``A omega / sqrt(T_floor/m)``), ``notes``
    (e.g. the small-amplitude floor flux used beyond its validity), ``floor_anisotropy``
    (``T_z / T`` the floor flux was evaluated at), ``wall_time``,
    ``solution`` (a :class:`Solution`, for ``guess=`` and :func:`profile_at`; None unless
    solve_bvp converged).
    """
    t_start = time.perf_counter()
    bed = Bed.from_inputs(N=N, N_A=N_A, d=d, m=m, e=e, e_w=e_w, A=A, f=f, g=g, Lx=Lx, Ly=Ly)
    cl = get_closure(closure)
    opts = options if options is not None else Options(tol=tol, max_nodes=max_nodes,
                                                       delta=delta)
    if not isinstance(opts, Options):
        raise ValueError(f"options={opts!r} must be a kinetic.Options")
    gs = None
    if guess is not None:
        sol_g = guess.attrs.get("solution") if hasattr(guess, "attrs") else guess
        if not isinstance(sol_g, Solution):
            raise ValueError("guess must be a converged result of kinetic.solve "
                             "(attrs['solution'] is a kinetic.Solution)")
        gs = sol_g
    attrs = {"inputs": bed.__dict__.copy(), "closure": cl.to_dict(),
             "options": opts.__dict__.copy(), "plug": None}
    return _finish(bed, cl, opts, gs, attrs, t_start, strict)


def _finish(bed, cl, opts, gs, attrs, t_start, strict):
    V2 = bed.V2
    no_ss = None
    if bed.e == 1.0 and bed.e_w == 1.0:
        no_ss = ("no steady state: e = 1 and e_w = 1, nothing dissipates, the floor's work "
                 "heats the bed without bound")
    elif V2 == 0.0:
        no_ss = ("no fluidised steady state: A f = 0, nothing drives the bed; it rests on "
                 "the floor (T = 0)")
    if no_ss is not None:
        attrs.update(status=Status.NO_STEADY_STATE, success=False, converged=False,
                     message=no_ss, nodes=0, residuals={}, wall_time=time.perf_counter()
                     - t_start)
        df = _empty(attrs)
        if strict:
            raise_for_status(df)
        return df

    ideal = cl.pressure is PressureModel.IDEAL
    if ideal:
        # the solved floor is hotter than the isothermal estimate (T falls with height),
        # by 20% at eta ~ 1 in the checks made; a factor 2 keeps this quick verdict safe,
        # the post-solve test below catches the rest
        eta_iso = _Model(bed, cl).isothermal_floor_packing()
        if not eta_iso < 2.0:
            return _not_applicable(bed, cl, attrs, t_start, strict, eta_iso, "the isothermal "
                                   "balance of floor input and dissipation")
    # intermediate iterates and guesses may overflow; the status says what came of it
    try:
        with np.errstate(all="ignore"):
            model, sol, info = _solve_core(bed, cl, opts, gs)
            info["bvp_iterations"] = int(sol.niter)  # of the last solve_bvp call
            converged = sol.status == 0 and model.Nh == bed.depth
            df = _table(model, sol, bed)
            res = _checks(model, sol, opts)
            plug = _plug(model, sol.x, df["eta"].to_numpy(), df["T"].to_numpy(),
                         df["z"].to_numpy(), opts)
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
        msg = (f"numerical failure inside the solver ({type(exc).__name__}: {exc}): an "
               "iterate left the range of floating point (T or eta overflowing); try a "
               "nearby solution as guess=, another closure set, or a shallower bed")
        attrs.update(status=Status.SINGULAR, success=False, converged=False, message=msg,
                     nodes=0, residuals={}, wall_time=time.perf_counter() - t_start,
                     solution=None)
        df = _empty(attrs)
        if strict:
            raise_for_status(df)
        return df
    if ideal and (not converged or plug is not None) and float(df["eta"].max()) >= 0.5:
        return _not_applicable(bed, cl, attrs, t_start, strict, float(df["eta"].max()),
                               "the solver's last iterate")
    bad = {k: float(v) for k, v in res.items()
           if k in ("energy", "mass", "bc_floor", "bc_top") and not v <= opts.check_tol}
    if plug is not None:
        status = Status.PLUG
        where = (f"T falls below {opts.t_collapse:g} of its maximum from z = "
                 f"{plug['z_collapse']:.4g} m (x = {plug['x_collapse']:.3g}) and eta reaches "
                 f"{plug['eta_max']:.6g} (limit {plug['eta_limit']:.3g}) from z = "
                 f"{plug['z_jam']:.4g} m; above z = {plug['z_plug']:.4g} m, "
                 f"{100 * plug['frozen_fraction']:.3g}% of the particles form a frozen plug, "
                 f"T_min/T_max = {plug['T_ratio']:.3g} (T e-folds every "
                 f"{plug['decay_length'] / bed.d:.3g} d in the plug)")
        msg = ("plug: " + where + ("" if converged else
               "; solve_bvp did not converge (" + sol.message + "), this is its last iterate")
               + (f"; post-solve checks exceed check_tol={opts.check_tol:g}: {bad}"
                  if bad and converged else "")
               + ". The kinetic model cannot describe a jammed solid; a dense closure "
               "(closure='dense') bounds eta but the plug remains for strongly inelastic, "
               "deep beds")
    elif not converged:
        status = {1: Status.MAX_NODES, 2: Status.SINGULAR, 3: Status.BC_TOLERANCE}.get(
            sol.status, Status.SINGULAR)
        msg = (f"solver failed: {sol.message}"
               + (f" (continuation in depth stopped at N_A d^2 = "
                  f"{info['continuation_failed_at_depth']:.4g} of {bed.depth:.4g})"
                  if "continuation_failed_at_depth" in info else "")
               + "; " + _advice(status, opts))
    else:
        if bad or not res["finite"]:
            status = Status.CHECK_FAILED
            msg = (f"converged, but post-solve checks exceed check_tol={opts.check_tol:g}: "
                   f"{bad}; tighten tol (now {opts.tol:g})")
        else:
            status = Status.CONVERGED
            msg = "converged: " + sol.message
    T = df["T"].to_numpy()
    eta = df["eta"].to_numpy()
    nu0 = math.sqrt(2.0 * bed.V2) / math.sqrt(T[0] / bed.m) if T[0] > 0 else float("inf")
    notes = []
    if cl.floor_flux is FloorFluxModel.SMALL_AMPLITUDE and nu0 > 0.2:
        notes.append(f"A omega / sqrt(T0/m) = {nu0:.3g} > 0.2: the small-amplitude floor flux "
                     f"is off by about nu0^2/8 = {100 * nu0 ** 2 / 8:.2g}% (more beyond "
                     "nu0 ~ 1); use a closure with floor_flux='exact'")
    X = df["T_z"].to_numpy() / np.where(T > 0, T, np.nan) if len(df) else np.ones(1)
    if cl.anisotropy and np.any(np.isfinite(X)):
        # T_x = (3 - X) T/2 and T_z = X T must both be positive for the Gaussian closure
        out = []
        if np.nanmax(X) >= 3.0:
            i = int(np.nanargmax(X))
            out.append(f"T_z/T = {X[i]:.4g} >= 3 (T_x < 0) at z = {df['z'].iloc[i]:.3g} m "
                       f"({np.count_nonzero(X >= 3.0)} of {len(X)} rows, from z = "
                       f"{df['z'].to_numpy()[X >= 3.0].min():.3g} to "
                       f"{df['z'].to_numpy()[X >= 3.0].max():.3g} m)")
        if np.nanmin(X) <= 0.0:
            i = int(np.nanargmin(X))
            out.append(f"T_z/T = {X[i]:.4g} <= 0 (T_z <= 0) at z = {df['z'].iloc[i]:.3g} m "
                       f"({np.count_nonzero(X <= 0.0)} of {len(X)} rows)")
        if out:
            why = ("; ".join(out) + ": the two-temperature Gaussian closure is beyond its "
                   "range 0 < T_z/T < 3 (a nearly ballistic, strongly inelastic floor layer)")
            notes.append(why)
            if status in (Status.CONVERGED, Status.CHECK_FAILED):
                status = Status.NOT_APPLICABLE
                msg = (f"closure {cl.name!r} does not apply: " + why + "; solve_bvp "
                       + ("converged" if converged else "did not converge")
                       + ", the table is its profile. Use a one-temperature set "
                       "(closure='garzo_dufty_knudsen')")
    if notes and status is not Status.NOT_APPLICABLE:
        msg += "; note: " + "; ".join(notes)
    attrs.update(nu0=nu0, notes=notes,
        floor_anisotropy=float(model.floor_anisotropy_y(sol.y[:, 0]))
        if T[0] > 0 and math.isfinite(T[0]) else float("nan"),
        status=status, success=status is Status.CONVERGED, converged=bool(converged),
        message=msg, residuals=res, nodes=int(len(sol.x)), plug=plug,
        T_floor=float(T[0]), T_top=float(T[-1]), eta_min=float(eta.min()),
        eta_max=float(eta.max()), J_bottom=float(df["J"].iloc[0]),
        z_top=float(df["z"].iloc[-1]), solver_info=info, bvp_status=int(sol.status),
        wall_time=time.perf_counter() - t_start,
        solution=Solution(sol.x.copy(), sol.y.copy(), sol.yp.copy(), bed, cl,
                          sol.rms_residuals.copy())
        if converged else None,
    )
    df.attrs.update(attrs)
    if strict:
        raise_for_status(df)
    return df


def _not_applicable(bed, cl, attrs, t_start, strict, eta, where):
    msg = (f"closure {cl.name!r} does not apply: it is an ideal gas (no excluded volume) and "
           f"{where} needs a volume fraction {eta:.3g} at the floor (N_A d^2 = "
           f"{bed.depth:.4g}); a dilute theory holds only for eta << 1. Use a dense set "
           "(closure='garzo_dufty' or 'lun')")
    attrs.update(status=Status.NOT_APPLICABLE, success=False, converged=False, message=msg,
                 nodes=0, residuals={}, eta_floor_estimate=float(eta),
                 wall_time=time.perf_counter() - t_start, solution=None)
    df = _empty(attrs)
    if strict:
        raise_for_status(df)
    return df


def raise_for_status(df) -> None:
    """Raise the named exception for a non-converged result of :func:`solve`."""
    st = df.attrs.get("status")
    if st is Status.CONVERGED:
        return
    cls = {Status.NO_STEADY_STATE: NoSteadyStateError, Status.PLUG: PlugError}.get(
        st, SolverError)
    raise cls(df.attrs.get("message", str(st)), st, dict(df.attrs))


def profile_at(df, x) -> pd.DataFrame:
    """The profile of a converged :func:`solve` result at particle fractions ``x`` in
    ``[0, 1 - delta]``, from the collocation solution itself (the C1 cubic spline of
    solve_bvp), not from interpolating the table.  Same columns as the table."""
    sol = df.attrs.get("solution")
    if sol is None:
        raise ValueError("profile_at needs a converged result (attrs['solution'] is None)")
    x = np.atleast_1d(np.asarray(x, dtype=float))
    s = -np.log1p(-x)
    if np.any(s < 0) or np.any(s > sol.s[-1] * (1 + 1e-12)):
        raise ValueError(f"x must lie in [0, {-math.expm1(-sol.s[-1]):.8g}]")
    model = make_model(sol.bed, sol.closure)
    spl = CubicHermiteSpline(sol.s, sol.y, sol.yp, axis=1)
    return _frame(model, s, spl(s), sol.bed)

"""Event-driven reference profiles of the kinetic check: simulation, statistics, tables.

Statistics. After the transient the bed is sampled ``n_phase`` times per drive period at the
centres of the phase bins (as ``studies.lab.measurement.run_profile``). The run is extended in
chunks until the window holds ``groups_target`` groups of at least ``tau_factor`` integrated
autocorrelation times each of the bed's total translational kinetic energy averaged over each
drive period (the period mean removes the part locked to the drive; Sokal's automatic
window, Sokal, "Monte Carlo methods in statistical mechanics", 1997, sec. 3: tau_int =
1 + 2 sum_{t=1}^{M} rho(t) with the smallest M >= c tau_int(M), c = 5), or until
``max_duration``. Standard errors (``*_se``) are the spread of the group means over
sqrt(groups) (``ProfileObserver``); groups of several tau_int are nearly independent.

Profile columns (SI; z from the floor's mean position, bins of ``bin_width``): ``count`` mean
number of centres in the bin, ``n`` number density of centres count / (Lx Ly dz) [m^-3],
``eta`` volume fraction (exact sphere caps in the slab), ``T`` the temperature with the mean
velocity of the same height and drive phase removed (``studies.fields``), ``T_time``,
``T_local``, ``Ek``, ``Ekx``, ``Eky``, ``Ekz`` as there, ``Tz`` the vertical temperature
m <(u_z - <u_z>)^2> with the same mean removed, ``Tz_over_T``, ``gamma`` dissipation per unit
volume [W/m^3]; each with ``*_se``.
"""
from __future__ import annotations

import functools
import math
import subprocess
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ...bed import PaperBed
from ...lab.autocorrelation import integrated_autocorrelation_time, period_means
from ...lab.driver import run as drive
from ...lab.fields import MOMENTS, ProfileObserver
from ...lab.storage import atomic_path
from .cases import (CASES, DEFAULT_DIR, FRICTION_CASES, MASK_FRACTION, SEARCH_FRACTION, TC,
                    Case, gas_state, reference_bed)

__all__ = ["measure", "run", "load", "temperature_minimum", "refresh_summary",
           "integrated_autocorrelation_time"]

_C, _M, _PX, _PY, _PZ, _SX, _SY, _SZ = (MOMENTS.index(k) for k in
                                        ("count", "mass", "px", "py", "pz", "sx", "sy", "sz"))


# ---------------------------------------------------------------------------- statistics
def _moment_columns(mom):
    """count-weighted T and T_z per height bin from moments summed over samples.

    ``mom``: (nz, n_phase, 8) in ``studies.fields`` slot order. Per (height, phase) cell with
    c >= 2 values, the component deviation D_a = (S_a - P_a^2 / M) c / (c - 1) (the
    small-sample correction of ``studies.fields``); T = sum_cells sum_a D_a / (3 sum c),
    T_z = sum_cells D_z / sum c. Returns (count sum, T, T_z) per bin.
    """
    c = mom[..., _C]
    ok = c >= 2
    m = np.where(ok, mom[..., _M], 1.0)
    corr = np.where(ok, c / np.where(ok, c - 1.0, 1.0), 0.0)
    dev = [(mom[..., s] - mom[..., p] ** 2 / m) * corr
           for s, p in ((_SX, _PX), (_SY, _PY), (_SZ, _PZ))]
    cnt = np.where(ok, c, 0.0).sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        T = (dev[0] + dev[1] + dev[2]).sum(axis=-1) / (3.0 * cnt)
        Tz = dev[2].sum(axis=-1) / cnt
    return c.sum(axis=-1), T, Tz


def _group_se(per_group):
    """Standard error over groups (axis 0), ignoring groups where a value is not finite."""
    a = np.asarray(per_group, dtype=float)
    good = np.isfinite(a).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.nansum(np.where(np.isfinite(a), a, 0.0), axis=0) / good
        dev = np.where(np.isfinite(a), a - mean, 0.0)
        sd = np.sqrt((dev ** 2).sum(axis=0) / np.maximum(good - 1, 1))
    return np.where(good >= 2, sd / np.sqrt(np.maximum(good, 1)), np.nan)


def temperature_minimum(z, T, T_se, d, T_groups=None, n_boot=200, seed=0):
    """Height [m] of an interior minimum of the profile T(z), its standard error, and whether
    there is one.

    The profile is smoothed by a running mean over one diameter; its lowest point z0 is refined
    by a parabola fitted (weights 1 / T_se^2) to the bins within 1.5 d of it. There is an
    interior minimum when z0 lies at least one diameter below the top of the range and the
    rise, the mean T over the top diameter less the mean T within d/2 of z0, exceeds twice its
    standard error: the spread of the rise over ``n_boot`` resamplings of the groups
    (``T_groups``: (groups, bins)), which keeps the correlation between bins, or without groups
    the per-bin ``T_se`` taken as independent. The standard error of the height is the spread
    of z0 over the same resamplings (NaN without groups).
    """
    z, T, T_se = (np.asarray(a, dtype=float) for a in (z, T, T_se))
    ok = np.isfinite(T) & np.isfinite(T_se)
    z, T, T_se = z[ok], T[ok], T_se[ok]
    G = None if T_groups is None else np.asarray(T_groups, dtype=float)[:, ok]
    zmin = _lowest(z, T, T_se, d)
    out = {"z": np.nan, "z_se": np.nan, "found": False, "z_lowest": zmin, "rise_over_se": np.nan}
    if not np.isfinite(zmin):
        return out
    top = z >= z[-1] - d
    here = np.abs(z - zmin) <= 0.5 * d
    if not here.any():
        return out
    rise = T[top].mean() - T[here].mean()
    se_rise = math.hypot(math.sqrt(np.sum(T_se[top] ** 2)) / top.sum(),
                         math.sqrt(np.sum(T_se[here] ** 2)) / here.sum())
    z_se = np.nan
    if G is not None:
        rng = np.random.default_rng(seed)
        zs, rises = [], []
        for _ in range(n_boot):
            Tb = np.nanmean(G[rng.integers(0, G.shape[0], G.shape[0])], axis=0)
            zs.append(_lowest(z, Tb, T_se, d))
            rises.append(np.nanmean(Tb[top]) - np.nanmean(Tb[here]))
        se_rise = float(np.nanstd(rises, ddof=1))
        zs = np.asarray(zs)
        if np.isfinite(zs).sum() >= 2:
            z_se = float(np.nanstd(zs, ddof=1))
    gap = rise / se_rise if se_rise > 0 else np.nan
    found = bool(zmin <= z[-1] - d and gap > 2.0)
    out.update({"rise_over_se": float(gap), "found": found,
                "z": zmin if found else np.nan, "z_se": z_se if found else np.nan})
    return out


def _lowest(z, T, T_se, d):
    """Height of the lowest point of T smoothed over one diameter, refined by a parabola."""
    ok = np.isfinite(T)
    z, T, T_se = z[ok], T[ok], T_se[ok]
    if z.size < 5:
        return np.nan
    dz = float(np.median(np.diff(z)))
    w = max(1, int(round(d / dz)))
    Ts = np.convolve(T, np.ones(w) / w, mode="same")
    # the running mean is biased where the window leaves the range: keep its interior
    half = w // 2
    lo, hi = half, z.size - (w - 1 - half)
    if hi - lo < 3:
        return np.nan
    i0 = lo + int(np.argmin(Ts[lo:hi]))
    near = np.abs(z - z[i0]) <= 1.5 * d
    z0 = z[i0]
    if near.sum() >= 4:
        p = np.polyfit(z[near] - z0, T[near], 2, w=1.0 / np.maximum(T_se[near], 1e-300))
        if p[0] > 0:
            zv = z0 - p[1] / (2 * p[0])
            if abs(zv - z0) <= 1.5 * d:
                z0 = zv
    return float(z0)


def refresh_summary(table_dir=DEFAULT_DIR):
    """Recompute the T-minimum columns of ``summary.csv`` from the stored profiles and groups
    (the same ``temperature_minimum`` as ``measure``; nothing is simulated)."""
    path = Path(table_dir) / "summary.csv"
    summ = pd.read_csv(path)
    for i, row in summ.iterrows():
        prof, groups, _ = load(row["case"], table_dir)
        tm = _ed_minimum(prof, groups, PaperBed().diameter)
        for k, v in tm.items():
            summ.loc[i, k] = v
    with atomic_path(path) as tmp:
        summ.to_csv(tmp, index=False, float_format="%.8g")
    return summ


def _ed_minimum(prof, groups, d):
    """Summary columns of ED's T minimum over the heights where n > 1% of its maximum."""
    n = prof["n"].to_numpy(float)
    wide = (n > SEARCH_FRACTION * np.nanmax(n)) & prof["T_se"].notna().to_numpy()
    G = groups.pivot(index="group", columns="z", values="T").to_numpy(float)[:, :len(prof)]
    tm = temperature_minimum(prof["z"].to_numpy(float)[wide], prof["T"].to_numpy(float)[wide],
                             prof["T_se"].to_numpy(float)[wide], d, T_groups=G[:, wide])
    return {"z_search_hi": float(prof["z"].to_numpy(float)[wide].max()), "z_Tmin": tm["z"],
            "z_Tmin_se": tm["z_se"], "has_Tmin": tm["found"], "z_Tlowest": tm["z_lowest"],
            "Tmin_rise_over_se": tm["rise_over_se"]}


# ---------------------------------------------------------------------------- measurement
@functools.lru_cache(maxsize=1)
def _commit() -> str:
    """HEAD (and whether this package differs from it) when first asked: ``run`` and ``measure``
    ask before simulating, so it names the code that was loaded, not a later HEAD."""
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent,
                             capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--",
                                "studies/experiments/kinetic_check"],
                               cwd=Path(__file__).resolve().parents[3], capture_output=True,
                               text=True, timeout=10).stdout.strip()
        return out.stdout.strip() + ("+modified kinetic_check" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def measure(case: Case, *, tc=TC, transient=2.0, min_duration=20.0, max_duration=300.0,
            wall_limit=None, bin_width=None, z_max=0.5, n_phase=8, block_periods=10,
            tau_factor=5.0, groups_target=20, groups_min=10, max_groups=40, seed=0,
            progress=False):
    """Event-driven reference of one case: (profile table, group profiles, summary dict,
    energy series: per drive period its start time, mean translational kinetic energy [J] and
    the floor's work since the window opened [J]).

    Parameters
    ----------
    tc : float
        t_c of the TC rule [s] (ed_bed; softdem runs at its default step).
    transient, min_duration, max_duration : float
        Simulated time [s] before sampling, and the bounds of the statistics window, which is
        extended (in chunks) until it holds ``groups_target`` groups of ``tau_factor``
        autocorrelation times of the bed's kinetic energy.
    wall_limit : float, optional
        Wall-time bound [s] of the statistics window (the run stops extending when it is hit).
    bin_width, z_max : float
        Height bins [m] (default d / 4, from the floor's lowest position to ``z_max``).
    block_periods : int
        Drive periods per observer block (the unit from which the groups are formed).
    """
    for name, val, ok, allowed in (
            ("transient", transient, transient >= 0, ">= 0 s"),
            ("min_duration", min_duration, min_duration > 0, "> 0 s"),
            ("max_duration", max_duration, max_duration >= min_duration, ">= min_duration"),
            ("tc", tc, tc >= 0, ">= 0 s"), ("tau_factor", tau_factor, tau_factor > 0, "> 0"),
            ("groups_min", groups_min, groups_min >= 2, ">= 2"),
            ("groups_target", groups_target, groups_target >= groups_min, ">= groups_min"),
            ("block_periods", block_periods, int(block_periods) >= 1, ">= 1")):
        if not ok:
            raise ValueError(f"{name}: got {val}; allowed {allowed}")
    _commit()
    bed = reference_bed(case)
    d, area = bed.diameter, bed.area
    bw = d / 4 if bin_width is None else float(bin_width)
    edges = bed.edges(bw, z_max)
    scene, state = gas_state(bed, seed, case.engine)
    if case.engine == "softdem":
        import softdem as mod
        opts = mod.Options(dissipation_edges=tuple(map(float, edges)))
    else:
        import ed_bed as mod
        opts = mod.Options(tc=float(tc), dissipation_edges=tuple(map(float, edges)))
    sim = mod.Simulation(scene, state, opts)
    period = bed.period
    interval = period / n_phase
    shift = 0.5 / n_phase - (bed.phase / (2 * np.pi)) % 1.0
    first = (np.ceil(transient * bed.frequency - shift) + shift) * period
    wall0 = time.perf_counter()
    sim.advance_to(first)
    wall_transient = time.perf_counter() - wall0
    obs = ProfileObserver(edges, area, n_phase=n_phase, block_samples=n_phase * int(block_periods),
                          n_blocks=groups_min)
    start = sim.ledger.to_dict()
    rows = []
    t_now, periods_done = first, 0
    target = int(round(min_duration * bed.frequency))
    wall_stats0 = time.perf_counter()
    tau = window = np.nan
    while True:
        t_end = first + target * period
        res = drive(sim, t_end, sample_interval=interval, first_sample=t_now, observers=[obs],
                    progress=progress, description=f"{case.engine} {case.name}")
        sim = res.simulation
        rows.append(res.ledger)
        t_now, periods_done = t_end, target
        led = pd.concat(rows, ignore_index=True)
        tau, window = integrated_autocorrelation_time(
            period_means(led["kinetic_translational"].to_numpy(), n_phase), period)
        duration = periods_done * period
        need = max(min_duration, groups_target * tau_factor * tau)
        out_of_wall = wall_limit is not None and time.perf_counter() - wall_stats0 > wall_limit
        if duration >= need * 0.999 or duration >= max_duration * 0.999 or out_of_wall:
            break
        # extend to the estimate (it may grow with the window: 10% more)
        target = int(np.ceil(min(max_duration, 1.1 * need) * bed.frequency / block_periods)
                     ) * int(block_periods)
    end = sim.ledger.to_dict()
    wall_stats = time.perf_counter() - wall_stats0
    duration = periods_done * period
    nb = len(obs.state_dict()["nsamp"])
    n_groups = int(max(2, min(max_groups, nb, np.floor(duration / (tau_factor * tau)))))
    obs.n_blocks = n_groups
    prof = obs.table()
    nz = len(prof)
    st = obs.state_dict()
    blocks, nsamp = st["blocks"][:, :nz], st["nsamp"]
    groups = np.array_split(np.arange(len(nsamp)), n_groups)
    # per-group count, T, T_z per bin; the pooled T_z
    count_all, T_all, Tz_all = _moment_columns(blocks.sum(axis=0))
    per = [_moment_columns(blocks[g].sum(axis=0)) for g in groups]
    g_n = np.array([p[0] / nsamp[g].sum() for p, g in zip(per, groups)])
    g_T = np.array([p[1] for p in per])
    g_Tz = np.array([p[2] for p in per])
    dz = np.diff(edges)[:nz]
    out = pd.DataFrame({"z": prof["z"], "count": prof["n"], "n": prof["n"] / (area * dz)})
    out["n_se"] = prof["n_se"] / (area * dz)
    out["count_se"] = prof["n_se"]
    for col in ("eta", "T", "T_time", "T_local", "Ek", "Ekx", "Eky", "Ekz", "gamma"):
        out[col] = prof[col]
        out[col + "_se"] = prof[col + "_se"]
    out["Tz"] = Tz_all
    out["Tz_se"] = _group_se(g_Tz)
    with np.errstate(invalid="ignore", divide="ignore"):
        out["Tz_over_T"] = Tz_all / T_all
        out["Tz_over_T_se"] = _group_se(g_Tz / g_T)
    gtab = pd.DataFrame({"group": np.repeat(np.arange(n_groups), nz),
                         "z": np.tile(prof["z"].to_numpy(), n_groups),
                         "n": (g_n / (area * dz)).ravel(), "T": g_T.ravel(), "Tz": g_Tz.ravel()})
    # group durations and the ledger's energies per group
    t_block = np.asarray(st["t"])
    t_bounds = [t_block[g[0]] for g in groups] + [float(st["t_last"]) + interval]
    led = pd.concat(rows, ignore_index=True)
    summary = _summary(case, bed, out, g_T, g_Tz, g_n, led, start, end, t_bounds, interval,
                       n_groups, tau, window, duration, groups_min)
    summary.update({"tc": float(tc), "transient": float(first), "seed": int(seed),
                    "bin_width": bw, "z_max": float(z_max), "n_phase": int(n_phase),
                    "block_periods": int(block_periods), "tau_factor": float(tau_factor),
                    "wall_transient": wall_transient, "wall_statistics": wall_stats,
                    "commit": _commit()})
    out.attrs.update(summary)
    ke = period_means(led["kinetic_translational"].to_numpy(), n_phase)
    fw = led["floor_work"].to_numpy()[::n_phase][:ke.size]
    energy = pd.DataFrame({"t": led["t"].to_numpy()[::n_phase][:ke.size], "KE": ke,
                           "floor_work": fw - start["floor_work"]})
    return out, gtab, summary, energy


def _summary(case, bed, prof, g_T, g_Tz, g_n, led, start, end, t_bounds, interval, n_groups,
             tau, window, duration, groups_min):
    area, d = bed.area, bed.diameter
    z = prof["z"].to_numpy()
    n = prof["n"].to_numpy()
    s = {"case": case.name, "e": case.restitution, "layers": case.layers, "N": case.n,
         "asserted": case.asserted, "engine": case.engine, "friction": case.friction,
         "tangential_restitution": case.tangential_restitution,
         "A": bed.amplitude, "f": bed.frequency,
         "duration": float(duration), "n_groups": int(n_groups),
         "group_seconds": float(duration / n_groups), "tau_KE": float(tau),
         "tau_window": float(window), "groups_over_tau": float(duration / n_groups / tau),
         "statistics_ok": bool(n_groups >= groups_min and duration / n_groups >= 4.999 * tau)}
    if case.engine == "ed_bed":
        coll = end["collisions"] - start["collisions"]
        tce = end["tc_elastic"] - start["tc_elastic"]
        s.update({"collisions": int(coll), "tc_elastic": int(tce),
                  "tc_fraction": float(tce / coll) if coll else 0.0,
                  "floor_collisions": int(end["floor_collisions"] - start["floor_collisions"]),
                  "collisions_per_sphere_s": float(coll / duration / case.n)})
    else:  # soft spheres: no TC rule, contacts are not counted as events
        s.update({"collisions": np.nan, "tc_elastic": np.nan, "tc_fraction": 0.0,
                  "floor_collisions": np.nan, "collisions_per_sphere_s": np.nan})
    # energy flows per unit area over the window and per group (ledger at the samples)
    t = led["t"].to_numpy()
    for key, col in (("floor_power", "floor_work"), ("dissipation", "dissipated")):
        total = (end[col] - start[col]) / duration / area
        per = []
        for a, b in zip(t_bounds[:-1], t_bounds[1:]):
            ia = int(np.searchsorted(t, a - 1e-9))
            ib = min(int(np.searchsorted(t, b - 1e-9)), len(t) - 1)
            per.append((led[col].iloc[ib] - led[col].iloc[ia]) / (t[ib] - t[ia]) / area)
        s[key] = float(total)
        s[key + "_se"] = float(np.std(per, ddof=1) / math.sqrt(len(per)))
    s["ledger_residual_rel"] = float(end["residual"] / max(
        abs(end["floor_work"]) + abs(end["dissipated"]) + abs(end["held_initial"]), 1e-300))
    # bed averages (count weighted) and the floor layer (centres below z = d)
    cw = g_n * 1.0
    T_bed = np.nansum(g_T * cw, axis=1) / np.nansum(np.where(np.isfinite(g_T), cw, 0), axis=1)
    s["T_bed"] = float(np.nansum(prof["T"] * n) / np.nansum(np.where(prof["T"].notna(), n, 0)))
    s["T_bed_se"] = float(_group_se(T_bed[:, None])[0])
    low = z < d
    wl = np.where(np.isfinite(g_T[:, low]), cw[:, low], 0.0)
    Tf = np.nansum(g_T[:, low] * wl, axis=1) / wl.sum(axis=1)
    Tzf = np.nansum(g_Tz[:, low] * wl, axis=1) / wl.sum(axis=1)
    w0 = np.where(prof["T"].notna().to_numpy()[low], n[low], 0.0)
    T_floor = float(np.nansum(prof["T"].to_numpy()[low] * w0) / w0.sum())
    Tz_floor = float(np.nansum(prof["Tz"].to_numpy()[low] * w0) / w0.sum())
    s.update({"T_floor": T_floor, "T_floor_se": float(_group_se(Tf[:, None])[0]),
              "Tz_over_T_floor": Tz_floor / T_floor,
              "Tz_over_T_floor_se": float(_group_se((Tzf / Tf)[:, None])[0])})
    # the exact Maxwellian floor flux at ED's floor temperature and the bed's weight
    import kinetic
    P0 = case.n * bed.mass * bed.gravity / area
    J = kinetic.floor_flux_exact(P0, T_floor, bed.mass, bed.amplitude, bed.frequency,
                                 bed.floor_restitution)
    s["floor_flux_exact_at_T_floor"] = float(J)
    s["floor_power_over_exact"] = float(s["floor_power"] / J)
    s["centres_in_table"] = float(prof["count"].sum())
    mask = n > MASK_FRACTION * np.nanmax(n)
    zm = z[mask]
    s["z_mask_lo"], s["z_mask_hi"] = float(zm.min()), float(zm.max())
    groups = pd.DataFrame({"group": np.repeat(np.arange(g_T.shape[0]), g_T.shape[1]),
                           "z": np.tile(z, g_T.shape[0]), "T": g_T.ravel()})
    s.update(_ed_minimum(prof, groups, d))
    return s


def run(cases=None, out=DEFAULT_DIR, *, tc=TC, transient=2.0, min_duration=20.0,
        max_duration=300.0, wall_limit=None, seed=0, progress=False, verbose=True):
    """Measure ``cases`` (default :data:`CASES`; names or Case objects) and write their tables
    to ``out``: ``<case>.csv`` (profile), ``<case>_groups.csv`` (per-group n, T, T_z),
    ``<case>_energy.csv`` (per drive period: t, mean KE, floor work),
    ``summary.csv`` (one row per case, merged with the rows already there). Returns the summary
    rows of these cases as a DataFrame."""
    _commit()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    chosen = []
    for c in (CASES if cases is None else cases):
        if isinstance(c, str):
            match = [k for k in CASES + FRICTION_CASES if k.name == c]
            if not match:
                raise ValueError(f"cases: unknown case {c!r}; known "
                                 f"{[k.name for k in CASES + FRICTION_CASES]}")
            c = match[0]
        chosen.append(c)
    rows = []
    for case in chosen:
        prof, groups, summ, energy = measure(
            case, tc=tc, transient=transient, min_duration=min_duration,
            max_duration=max_duration, wall_limit=wall_limit, seed=seed, progress=progress)
        with atomic_path(out / f"{case.name}.csv") as tmp:
            prof.to_csv(tmp, index=False, float_format="%.8g")
        with atomic_path(out / f"{case.name}_groups.csv") as tmp:
            groups.to_csv(tmp, index=False, float_format="%.8g")
        with atomic_path(out / f"{case.name}_energy.csv") as tmp:
            energy.to_csv(tmp, index=False, float_format="%.8g")
        _merge_summary(out / "summary.csv", summ)
        rows.append(summ)
        if verbose:
            print(f"{case.name}: N={case.n} {summ['duration']:.0f} s, "
                  f"tau_KE={summ['tau_KE']:.3g} s, {summ['n_groups']} groups, "
                  f"T_bed={summ['T_bed']:.4g}+-{summ['T_bed_se']:.2g} J, "
                  f"tc_fraction={summ['tc_fraction']:.2e}, "
                  f"Tz/T_floor={summ['Tz_over_T_floor']:.3f}, "
                  f"floor {summ['floor_power']:.4g}+-{summ['floor_power_se']:.2g} W/m^2, "
                  f"z_Tmin={summ['z_Tmin']:.4g}, wall {summ['wall_statistics']:.0f} s", flush=True)
    return pd.DataFrame(rows)


def _merge_summary(path, row):
    old = pd.read_csv(path) if path.exists() else pd.DataFrame()
    if len(old):
        old = old[old["case"] != row["case"]]
    new = pd.concat([old, pd.DataFrame([row])], ignore_index=True)
    order = {c.name: i for i, c in enumerate(CASES + FRICTION_CASES)}
    new = new.sort_values("case", key=lambda s: s.map(lambda x: order.get(x, 99)))
    with atomic_path(path) as tmp:
        new.to_csv(tmp, index=False, float_format="%.8g")


def _case_of(s) -> Case:
    """The Case of a summary row (rows written before the frictional fields: smooth ED)."""
    def get(key, default):
        v = s.get(key, default)
        return default if isinstance(v, float) and math.isnan(v) else v
    return Case(float(s["e"]), float(s["layers"]), bool(s["asserted"]),
                engine=str(get("engine", "ed_bed")), friction=float(get("friction", 0.0)),
                tangential_restitution=float(get("tangential_restitution", -1.0)))


def load(case, table_dir=DEFAULT_DIR):
    """(profile, groups, summary row) of a stored case (name or Case)."""
    table_dir = Path(table_dir)
    name = case if isinstance(case, str) else case.name
    path = table_dir / f"{name}.csv"
    if not path.exists():
        raise FileNotFoundError(f"no stored reference {path}; make it with "
                                f"studies.experiments.kinetic_check.run(cases=[{name!r}])")
    prof = pd.read_csv(path)
    gpath = table_dir / f"{name}_groups.csv"
    groups = pd.read_csv(gpath) if gpath.exists() else None
    summ = pd.read_csv(table_dir / "summary.csv").set_index("case").loc[name].to_dict()
    summ["case"] = name
    return prof, groups, summ

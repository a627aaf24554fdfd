"""The hard-sphere limits of both engines at the map's deep points.

Event-driven spheres need the TC rule (Luding & McNamara, Granular Matter 1, 113 (1998): a
collision within t_c of a partner's previous one is elastic) to get through inelastic collapse;
the soft spheres collide for a Hertz contact time t_H ~ E^(-2/5) (Johnson, Contact Mechanics,
eq. 11.47). At a few (e, N_L) points this runs smooth ED at fixed t_c (``TCS``) and
frictionless softdem at Young's moduli ``MODULI`` (G = E; the step follows t_H,
``study._dem_time_step``), with the same start, transient and window, and asks: does ED's bed
tend to a limit as t_c falls (successive t_c give profiles equal within their noise), or does
it cluster (the dense fraction grows and T falls with t_c); does softdem tend to ED's limit as
t_H falls; and is the ED-DEM difference ordered by nu t_H, the collision frequency times the
contact time (the fraction of its time a sphere spends in contact).

``limits`` gives two tables: ``cases`` (a row per run: bed T = sum n T / sum n with its SE over
the groups, the TC-elastic fraction, nu, t_H at the bed's mean relative thermal speed
4 sqrt(T / (pi m)), nu t_H, the dense fraction, the local heat-flux tests of the lun set) and
``differences`` (a row per compared pair: relative L2 difference of T(z) and n(z) over the bins
both hold (n above 5% of its maximum) and its noise floor, the L2 norm of the two profiles'
combined standard errors relative to the reference, which an independent re-run of the same
bed would give; the relative change of the bed T with its SE). ED runs are compared with the
next larger t_c; DEM runs with ED at the smallest t_c that ran (``reference``), nu t_H of a
DEM run being ED's nu times the DEM's t_H.
"""
from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ...cli import executor_from, study_parser
from ...lab.cache import CaseCache, sweep, versions
from ...lab.fields import slab_volumes
from ...lab.storage import write_json, write_table
from .study import (Statistics, _canon, _config_bed, _measured, _window, case_config, case_rows,
                    measure_case)

__all__ = ["POINTS", "DRIVE", "TCS", "MODULI", "LIMITS_STATISTICS", "CLUSTER_SHARE", "limit_configs",
           "dense_groups", "summary", "dem_against_ed",
           "bed_temperature", "profile_difference", "limits", "plot_limits", "main"]

POINTS = ((0.9, 8.0), (0.5, 8.0), (0.9, 16.0), (0.5, 16.0))
DRIVE = "A1mm_f50"
TCS = (1e-5, 1e-6, 1e-7)             # [s], largest first
MODULI = (1e8, 1e9, 1e10)            # [Pa], the paper's first
LIMITS_STATISTICS = Statistics(transient=3.0, min_duration=6.0, max_duration=6.0, wall_cap=300.0,
                               groups_target=10, groups_min=4, max_groups=20)
MASK_FRACTION = 0.05


def limit_configs(points=POINTS, drive=DRIVE, tcs=TCS, moduli=MODULI,
                  engines=("ed_bed", "softdem"), stats=LIMITS_STATISTICS, seeds=(0,)) -> list:
    """Case configurations, point by point and seed by seed (the lattice gas's jitter and
    velocities, ``PaperBed.gas_state``): ED at each t_c, then softdem at each modulus."""
    out = []
    for e, L in points:
        for seed in seeds:
            if "ed_bed" in engines:
                out += [case_config(e, L, drive, "ed_bed", stats, seed, tc=tc) for tc in tcs]
            if "softdem" in engines:
                out += [case_config(e, L, drive, "softdem", stats, seed, youngs_modulus=E)
                        for E in moduli]
    return out


#: a bed holds a dense cluster when more than this share of its spheres sits where eta,
#: averaged over one diameter, exceeds 0.6 (``study``'s ``dense_fraction``)
CLUSTER_SHARE = 0.1


def dense_groups(prof, bed) -> float:
    """The fraction of the statistics groups in which the bed holds a dense cluster
    (``CLUSTER_SHARE``): near 0 or 1 when the state lasts the window, between when it comes
    and goes. Per group, eta(z) is the sphere volume of its centre density,
    the sphere volume in each slab of centres at the bins' middles at its centre density
    (``studies.lab.fields.slab_volumes``, as ``ProfileObserver``'s eta), averaged over one
    diameter as ``dense_fraction``."""
    g = prof.attrs.get("groups") or {}
    if not g:
        return np.nan
    Gn = np.nan_to_num(np.asarray(g["n"], float))
    z = prof["z"].to_numpy(float)[:Gn.shape[1]]
    dz = prof.attrs["bin_width"]
    edges = np.append(z - dz / 2, z[-1] + dz / 2)
    V = slab_volumes(edges, z, np.full(z.size, bed.radius))   # (centre bin, slab bin) [m^3]
    w = max(1, int(round(bed.diameter / dz)))
    share = []
    for n in Gn:
        eta = np.convolve((n * dz) @ V / dz, _window(w), mode="same")
        share.append(n[eta > 0.6].sum() / max(n.sum(), 1e-300))
    return float(np.mean(np.array(share) > CLUSTER_SHARE))


def bed_temperature(prof) -> tuple:
    """(T_bed, se) [J]: the number-weighted mean of T(z), sum n T / sum n, over the whole
    window, and the standard error of the group means (``attrs['groups']``)."""
    n = np.nan_to_num(prof["n_density"].to_numpy(float))
    T = prof["T"].to_numpy(float)
    ok = np.isfinite(T) & (n > 0)
    T_bed = float(np.sum(n[ok] * T[ok]) / np.sum(n[ok])) if ok.any() else np.nan
    g = prof.attrs.get("groups") or {}
    if not g:
        return T_bed, np.nan
    Gn = np.nan_to_num(np.asarray(g["n"], float))
    GT = np.asarray(g["T"], float)
    ok = np.isfinite(GT) & (Gn > 0)
    per = (np.where(ok, Gn * GT, 0).sum(1) / np.where(ok, Gn, 0).sum(1))
    return T_bed, float(np.std(per, ddof=1) / np.sqrt(per.size)) if per.size >= 2 else np.nan


def _n_se(prof):
    return prof["n_se"].to_numpy(float) / (prof.attrs["_area"] * prof.attrs["bin_width"])


def profile_difference(ref, other, q) -> tuple:
    """(relative L2 difference, its noise floor) of column ``q`` (``'T'`` or ``'n_density'``)
    of ``other`` against ``ref``, over the bins where both have n above ``MASK_FRACTION`` of
    their maximum: ||other - ref|| / ||ref|| and ||sqrt(se_ref^2 + se_other^2)|| / ||ref||
    (the expected difference of two independent runs of one bed)."""
    k = min(len(ref), len(other))
    a, b = ref.iloc[:k], other.iloc[:k]
    na, nb = a["n_density"].to_numpy(float), b["n_density"].to_numpy(float)
    mask = (na > MASK_FRACTION * np.nanmax(na)) & (nb > MASK_FRACTION * np.nanmax(nb))
    x, y = a[q].to_numpy(float), b[q].to_numpy(float)
    if q == "T":
        sx, sy = a["T_se"].to_numpy(float), b["T_se"].to_numpy(float)
    else:
        sx, sy = _n_se(a), _n_se(b)
    ok = mask & np.isfinite(x) & np.isfinite(y)
    if not ok.any():
        return np.nan, np.nan
    norm = np.linalg.norm(x[ok])
    noise = np.sqrt(np.nansum(sx[ok] ** 2 + sy[ok] ** 2))
    return float(np.linalg.norm(y[ok] - x[ok]) / norm), float(noise / norm)


def _case_row(config, prof, n_boot):
    rows = case_rows(config, prof, n_boot=n_boot)
    pick = [r for r in rows if r.get("closure") == "lun"] or rows
    r = pick[0]
    bed = _config_bed(config)
    T_bed, T_se = bed_temperature(prof) if len(prof) else (np.nan, np.nan)
    keep = ("status", "capped", "duration", "n_groups", "tau_KE", "tc_fraction",
            "collision_frequency", "t_contact", "nu_tcontact", "dense_fraction", "eta_max",
            "T/Ek", "Kn_mid", "err_T", "err_n", "err_eos", "err_q", "err_q_meas",
            "err_q_meas_se", "q_scale", "err_q_shape", "J_balance", "drive_share", "err_gamma",
            "wall", "tc_failed",
            "transient_done", "usable")
    return {"engine": config["engine"], "restitution": config["restitution"],
            "layers": config["layers"], "seed": config.get("seed", 0), "N": bed.n,
            "tc": config.get("tc", np.nan),
            "youngs_modulus": bed.youngs_modulus, "dt": prof.attrs.get("dt", np.nan),
            "T_bed": T_bed, "T_bed_se": T_se,
            "Ek_bed": prof.attrs.get("bulk", {}).get("Ek", np.nan),
            "clustered_groups": dense_groups(prof, bed) if len(prof) else np.nan,
            **{k: r.get(k, np.nan) for k in keep}}


def _differences(cases, profiles, configs):
    import ed_bed
    rows = []
    for (e, L, seed), g in cases.groupby(["restitution", "layers", "seed"], sort=False):
        ed = g[(g["engine"] == "ed_bed") & g["T_bed"].notna()].sort_values("tc", ascending=False)
        dem = g[(g["engine"] == "softdem") & g["T_bed"].notna()].sort_values("youngs_modulus")
        pairs = [(a, b, "ed t_c") for a, b in zip(ed.index[:-1], ed.index[1:])]
        ref = ed.index[-1] if len(ed) else None
        pairs += [(ref, b, "dem vs ed") for b in dem.index] if ref is not None else []
        pairs += [(a, b, "dem E") for a, b in zip(dem.index[:-1], dem.index[1:])]
        for ia, ib, kind in pairs:
            a, b = cases.loc[ia], cases.loc[ib]
            pa, pb = profiles[ia], profiles[ib]
            row = {"restitution": e, "layers": L, "seed": seed, "compare": kind,
                   "ref": _label(a), "other": _label(b)}
            for q, name in (("T", "T"), ("n_density", "n")):
                row[f"diff_{name}"], row[f"noise_{name}"] = profile_difference(pa, pb, q)
            row["dT_bed"] = b["T_bed"] / a["T_bed"] - 1
            row["dT_bed_se"] = (b["T_bed"] / a["T_bed"]) * math.hypot(
                a["T_bed_se"] / a["T_bed"], b["T_bed_se"] / b["T_bed"])
            if kind == "dem vs ed":
                # the DEM's contact time at ED's thermal speed, times ED's collision frequency
                bed = _config_bed(configs[ib])
                m = bed.mass
                v = 4 * math.sqrt(a["T_bed"] / (math.pi * m))
                tH = ed_bed.hertz_contact_time(bed.radius, bed.density, bed.youngs_modulus,
                                               bed.poisson_ratio, v)
                row["t_contact"] = tH
                row["nu_tcontact"] = a["collision_frequency"] * tH
            rows.append(row)
    return pd.DataFrame(rows)


def _label(r):
    if r["engine"] == "ed_bed":
        return f"ed t_c={r['tc']:.0e}"
    return f"dem E={r['youngs_modulus']:.0e}"


def _mean(x):
    return float(np.mean(x)) if len(x) else np.nan


def summary(cases) -> pd.DataFrame:
    """Per point, engine and setting (t_c or E), over the seeds: the mean bed T, its spread
    (``T_bed_seed_se``: the SE of the seeds' mean; within one run ``T_bed_se`` misses a state
    that lasts the window), the share of the groups with a dense cluster (``clustered_time``,
    ``dense_groups``) over the seeds, the mean T of the runs free of a cluster throughout and of
    those clustered throughout (``T_bed_free``, ``T_bed_clustered``, with their counts), and
    the means of the
    TC-elastic fraction, nu t_H and the dense fraction."""
    rows = []
    c = cases.assign(tc=cases["tc"].fillna(0.0))
    for key, g in c.groupby(["restitution", "layers", "engine", "tc", "youngs_modulus"], sort=False):
        g = g[g["T_bed"].notna()]
        if len(g) == 0:
            continue
        T = g["T_bed"].to_numpy(float)
        rows.append(dict(zip(("restitution", "layers", "engine", "tc", "youngs_modulus"), key),
                         seeds=len(g), T_bed=T.mean(),
                         T_bed_seed_se=T.std(ddof=1) / np.sqrt(len(T)) if len(T) > 1 else np.nan,
                         T_bed_min=T.min(), T_bed_max=T.max(),
                         clustered_time=g["clustered_groups"].mean(),
                         T_bed_free=_mean(g.loc[g["clustered_groups"] == 0, "T_bed"]),
                         seeds_free=int((g["clustered_groups"] == 0).sum()),
                         T_bed_clustered=_mean(g.loc[g["clustered_groups"] == 1, "T_bed"]),
                         seeds_clustered=int((g["clustered_groups"] == 1).sum()),
                         T_bed_se=g["T_bed_se"].mean(),
                         **{k: g[k].mean() for k in ("tc_fraction", "nu_tcontact", "t_contact",
                                                     "dense_fraction", "err_q", "err_q_meas",
                                                     "J_balance", "drive_share", "duration",
                                                     "wall")}))
    out = pd.DataFrame(rows)
    if len(out):
        out.loc[out["tc"] == 0.0, "tc"] = np.nan
    return out


def dem_against_ed(summ) -> pd.DataFrame:
    """Per point and modulus: softdem's bed T against ED's at the smallest t_c run, over all
    seeds (``dT_all``, SE from both seed spreads, or the in-run SE when one seed) and against
    ED's runs in the same state (free of a cluster or clustered throughout, ``dT_state``), with
    nu t_H: ED's collision frequency times the DEM's Hertz time at ED's thermal speed (t_H
    at the same speed scales as E^(-2/5))."""
    rows = []
    for (e, L), g in summ.groupby(["restitution", "layers"], sort=False):
        ed = g[g["engine"] == "ed_bed"].sort_values("tc")
        if len(ed) == 0:
            continue
        r = ed.iloc[0]
        nu = r["nu_tcontact"] / r["t_contact"]
        for _, d in g[g["engine"] == "softdem"].iterrows():
            state = "clustered" if d["clustered_time"] > 0.5 else "free"
            T_state = r[f"T_bed_{state}"]
            se_ed = r["T_bed_seed_se"] if np.isfinite(r["T_bed_seed_se"]) else r["T_bed_se"]
            se_dem = d["T_bed_seed_se"] if np.isfinite(d["T_bed_seed_se"]) else d["T_bed_se"]
            ratio = d["T_bed"] / r["T_bed"]
            rows.append({"restitution": e, "layers": L, "youngs_modulus": d["youngs_modulus"],
                         "ed_tc": r["tc"], "T_dem": d["T_bed"], "T_ed": r["T_bed"],
                         "dT_all": ratio - 1,
                         "dT_all_se": ratio * math.hypot(se_ed / r["T_bed"], se_dem / d["T_bed"]),
                         "dem_state": state, "T_ed_state": T_state,
                         "seeds_state": r[f"seeds_{state}"],
                         "dT_state": d["T_bed"] / T_state - 1,
                         "nu_tcontact": nu * r["t_contact"]
                         * (d["youngs_modulus"] / r["youngs_modulus"]) ** -0.4})
    return pd.DataFrame(rows)


def limits(points=POINTS, drive=DRIVE, tcs=TCS, moduli=MODULI, engines=("ed_bed", "softdem"),
           stats=LIMITS_STATISTICS, out="studies_out/breakdown_limits", cache=None,
           executor=None, max_workers=None, progress=True, n_boot=40, only_cached=False,
           seeds=(0,)):
    """Run (or read from the cache) the limit cases; returns (cases, differences) and writes
    ``limits_cases.*``, ``limits_summary.*`` (``summary``), ``limits_differences.*``,
    ``limits_profiles.parquet`` and ``limits.png`` under ``out``."""
    out = Path(out)
    cache = CaseCache(out / "cases" if cache is None else cache)
    configs = limit_configs(points, drive, tcs, moduli, engines, stats, seeds)
    wall0 = time.perf_counter()
    found = _measured(cache.folder)
    tables = [found.get(_canon(c)) for c in configs]
    todo = [i for i, t in enumerate(tables) if t is None]
    if todo and not only_cached:
        done = sweep(measure_case, [configs[i] for i in todo], cache, executor=executor,
                     max_workers=max_workers, progress=progress, description="limits")
        for i, t in zip(todo, done):
            tables[i] = t
    keep = [i for i, t in enumerate(tables) if t is not None]
    configs, tables = [configs[i] for i in keep], [tables[i] for i in keep]
    rows, profiles = [], {}
    for k, (c, p) in enumerate(zip(configs, tables)):
        rows.append(_case_row(c, p, n_boot))
        p = p.copy()
        p.attrs = dict(p.attrs, _area=_config_bed(c).area)
        profiles[k] = p
    cases = pd.DataFrame(rows)
    diffs = _differences(cases, profiles, configs) if len(cases) else pd.DataFrame()
    out.mkdir(parents=True, exist_ok=True)
    write_table(cases, out / "limits_cases")
    write_table(diffs, out / "limits_differences")
    summ = summary(cases) if len(cases) else pd.DataFrame()
    write_table(summ, out / "limits_summary")
    write_table(dem_against_ed(summ) if len(summ) else pd.DataFrame(), out / "limits_dem_vs_ed")
    raw = [p[[c for c in ("z", "n_density", "n_se", "T", "T_se", "eta", "Ek", "q_z_pec",
                          "q_z_pec_se", "J_z_lab", "q_z_drive") if c in p]].assign(
               engine=c["engine"], restitution=c["restitution"], layers=c["layers"],
               seed=c.get("seed", 0),
               tc=c.get("tc", np.nan), youngs_modulus=_config_bed(c).youngs_modulus)
           for c, p in zip(configs, profiles.values()) if len(p)]
    if raw:
        write_table(pd.concat(raw, ignore_index=True), out / "limits_profiles")
    write_json(out / "limits_config.json",
               {"points": [list(p) for p in points], "drive": drive, "tcs": list(tcs),
                "moduli": list(moduli), "engines": list(engines), "seeds": list(seeds),
                "statistics": dataclasses.asdict(stats),
                "wall_seconds": time.perf_counter() - wall0, "versions": versions()})
    try:
        plot_limits(cases, profiles, out / "limits.png")
    except (ValueError, KeyError) as exc:
        print(f"limits.png skipped: {exc}")
    return cases, diffs


def plot_limits(cases, profiles, path):
    """Per point: the bed T against the time scale (ED: t_c; DEM: its Hertz time t_H), each
    run a marker (filled: free of a cluster; open: clustered in half its groups or more) with
    its 2-SE bar and the seeds' mean joined; below, T(z) of every run of the first seed."""
    from ...figures import save_figure, subplots
    pts = list(dict.fromkeys(zip(cases["restitution"], cases["layers"])))
    if not pts:
        raise ValueError("no cases to draw")
    fig, axes = subplots(2, len(pts), figsize=(3.6 * len(pts), 6.5), squeeze=False,
                         constrained_layout=True)
    for j, (e, L) in enumerate(pts):
        g = cases[(cases["restitution"] == e) & (cases["layers"] == L)]
        ax = axes[0][j]
        for eng, colour in (("ed_bed", "C0"), ("softdem", "C1")):
            h = g[g["engine"] == eng].assign(x=lambda d: d["tc"] if eng == "ed_bed" else d["t_contact"])
            if len(h) == 0:
                continue
            key = "tc" if eng == "ed_bed" else "youngs_modulus"
            mean = h.groupby(key).agg(x=("x", "mean"), T=("T_bed", "mean")).sort_values("x")
            ax.plot(mean["x"], mean["T"], "-", color=colour,
                    label="ED, x = t_c" if eng == "ed_bed" else "DEM, x = t_H")
            for _, r in h.iterrows():
                ax.errorbar(r["x"], r["T_bed"], yerr=2 * np.nan_to_num(r["T_bed_se"]), fmt="o",
                            ms=4, color=colour,
                            mfc="none" if r["clustered_groups"] >= 0.5 else colour)
        ax.set_xscale("log")
        ax.set_xlabel("t_c or t_H [s]")
        ax.set_ylabel("bed T [J]")
        ax.set_title(f"e={e:g}, N_L={L:g} (open: clustered)", fontsize=9)
        ax.legend(fontsize=6)
        ax = axes[1][j]
        first = g["seed"].min()
        for i in g.index[g["seed"] == first]:
            p = profiles[i]
            if "T" not in p:            # a failed run (event storm) has no profile
                continue
            lab = _label(cases.loc[i])
            ax.plot(p["z"] / 0.012, p["T"], lw=1, ls="-" if "ed" in lab else "--", label=lab)
        ax.set_xlabel("z / d")
        ax.set_ylabel(f"T [J] (seed {first})")
        ax.legend(fontsize=5)
    return save_figure(fig, path)


def main(argv=None) -> int:
    p = study_parser("breakdown limits", __doc__, engines=False)
    p.set_defaults(out="studies_out/breakdown_limits")
    p.add_argument("--engines", default="ed_bed,softdem")
    p.add_argument("--points", default=None, help="e:N_L,... (default: %s)"
                   % ",".join(f"{e:g}:{L:g}" for e, L in POINTS))
    p.add_argument("--tcs", default=None, help="comma-separated t_c [s]")
    p.add_argument("--moduli", default=None, help="comma-separated E [Pa]")
    p.add_argument("--min-duration", type=float, default=None)
    p.add_argument("--wall-cap", type=float, default=None)
    p.add_argument("--seeds", default="0", help="comma-separated seeds of the start")
    p.add_argument("--from-cache", action="store_true", help="analyse the cached cases only")
    a = p.parse_args(argv)
    points = (tuple(tuple(float(v) for v in s.split(":")) for s in a.points.split(","))
              if a.points else POINTS)
    tcs = tuple(float(x) for x in a.tcs.split(",")) if a.tcs else TCS
    moduli = tuple(float(x) for x in a.moduli.split(",")) if a.moduli else MODULI
    stats = LIMITS_STATISTICS
    if a.min_duration is not None:
        stats = dataclasses.replace(stats, min_duration=a.min_duration, max_duration=a.min_duration)
    if a.wall_cap is not None:
        stats = dataclasses.replace(stats, wall_cap=a.wall_cap)
    cases, diffs = limits(points, tcs=tcs, moduli=moduli, engines=tuple(a.engines.split(",")),
                          stats=stats, out=a.out, cache=a.cache, executor=executor_from(a),
                          max_workers=a.workers, only_cached=a.from_cache,
                          seeds=tuple(int(x) for x in a.seeds.split(",")))
    cols = ["engine", "restitution", "layers", "seed", "tc", "youngs_modulus", "T_bed", "T_bed_se",
            "clustered_groups",
            "tc_fraction", "nu_tcontact", "dense_fraction", "err_q", "err_q_meas", "J_balance",
            "capped", "duration", "wall"]
    with pd.option_context("display.max_columns", 40, "display.width", 250,
                           "display.float_format", "{:.3g}".format):
        print(cases[[c for c in cols if c in cases]])
        print(diffs)
        print(summary(cases) if len(cases) else "")
    return 0

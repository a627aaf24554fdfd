"""softdem against LIGGGHTS over drives x packings x contact rules, with honest error bars.

Each case is one run of one code at one drive from one packing: LIGGGHTS's bed poured with
insertion seed ``seed`` and settled (``settle_liggghts``), vibrated by LIGGGHTS, or the same
settled bed (same positions, at rest, no contact history) vibrated by softdem with the given
``contact_rules``; both sampled at the same time steps (the dump's) by the same observers
(``studies.lab.fields.ProfileObserver`` in blocks of ``base_block`` seconds, and
``BedSeries``: the bed's total translational kinetic energy and its centre-of-mass height per
sample). A finished case is stored in ``work/cases/<label>-<key>.npz`` and ``.json``
(key: SHA-256 of its configuration; the JSON, written last, marks it complete), so a rerun of
the grid does only the missing cases. The cache is keyed by the configuration, not by the
code: after a change of either engine, remove the folder.

``analyse_drive`` reads a drive's cases: per run the integrated autocorrelation time of the
total Ek and of the centre of mass (``statistics.autocorrelation_time``), one block length
for the drive of ``BLOCK_FACTOR`` times the largest of them, per run every estimate with its
block-jackknife error, and per code and rule set the packings pooled (``statistics.pool``:
mean, SE from the packings' spread, SE from the block errors). Comparisons use z = diff /
sqrt(se_1^2 + se_2^2) with ``Pooled.se``, the larger of the two errors of each side.

``python -m studies peer liggghts --grid [--drives 2:20,1:70,1:100] [--seeds 3]
[--rules softdem,liggghts] [--transient 1 --duration 4] [--work DIR] [--out DIR]``
"""
from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ..bed import PaperBed
from ..lab.fields import ProfileObserver
from ..lab.observers import Observer
from ..lab.storage import write_json, write_npz, write_table
from .liggghts import PACKING_SEEDS, LiggghtsMissing, run_liggghts, settle_liggghts
from .statistics import (autocorrelation_time, block_groups, block_jackknife, pool,
                         z_score)

__all__ = ["Case", "BedSeries", "RULE_FLAGS", "BLOCK_FACTOR", "BED_MASS_FRACTION",
           "run_case", "store_case", "load_case", "case_estimates", "analyse_drive", "rules_table",
           "plot_drive", "main"]

#: the five ``softdem.ContactRules`` flags, each LIGGGHTS 3.8's rule where softdem differs
RULE_FLAGS = {1: "SPRING_CAP", 2: "TENSION_FRICTION", 4: "PROJECTED_HISTORY",
              8: "NO_LEAK_COMPENSATION", 16: "EULER_FLOOR"}
#: blocks are this many times the largest integrated autocorrelation time of the drive
BLOCK_FACTOR = 5.0
#: the bed's bins: from the floor up to where this fraction of the spheres lies below
BED_MASS_FRACTION = 0.99
#: bed quantities (per run: value and jackknife SE) in table order
QUANTITIES = ("Ek", "T", "T_over_Ek", "zcm", "zcm_std")
#: per-bin profiles compared
PROFILE_COLUMNS = ("Ek", "T", "eta")


def _rules_name(rules) -> str:
    """Canonical name of a rule set: 'softdem', 'liggghts' or the flags' integer."""
    if isinstance(rules, str):
        if rules in ("softdem", "liggghts"):
            return rules
        if rules.isdigit():
            rules = int(rules)
        else:
            raise ValueError(f"rules: must be 'softdem', 'liggghts' or an integer 0-31, got {rules!r}")
    if isinstance(rules, bool) or not isinstance(rules, (int, np.integer)) or not 0 <= rules <= 31:
        raise ValueError(f"rules: must be 'softdem', 'liggghts' or an integer 0-31, got {rules!r}")
    return {0: "softdem", 31: "liggghts"}.get(int(rules), str(int(rules)))


@dataclasses.dataclass(frozen=True)
class Case:
    """One run: ``code`` ("liggghts" or "softdem") at A [m], f [Hz] from the packing of
    LIGGGHTS's insertion ``seed``; softdem's ``rules`` ('softdem', 'liggghts' or flags 0-31;
    None for LIGGGHTS); ``transient`` [s] unrecorded, then ``duration`` [s] sampled every
    ``dump_every`` steps of ``dt`` [s]; profiles accumulated in blocks of ``base_block`` [s]
    with ``n_phase`` drive-phase bins; LIGGGHTS settles the pour for ``tsettle`` [s]."""
    code: str
    amplitude: float
    frequency: float
    seed: int
    rules: object = None
    transient: float = 1.0
    duration: float = 4.0
    dt: float = 1e-5
    dump_every: int = 197
    tsettle: float = 1.5
    base_block: float = 0.05
    n_phase: int = 8

    def __post_init__(self):
        if self.code not in ("liggghts", "softdem"):
            raise ValueError(f"Case.code: must be 'liggghts' or 'softdem', got {self.code!r}")
        if self.code == "liggghts":
            if self.rules is not None:
                raise ValueError(f"Case.rules: LIGGGHTS has its own rules; must be None, got {self.rules!r}")
        else:
            object.__setattr__(self, "rules", _rules_name("softdem" if self.rules is None else self.rules))
        for name in ("amplitude", "frequency", "duration", "dt", "tsettle", "base_block"):
            val = getattr(self, name)
            if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
                raise ValueError(f"Case.{name}: must be finite and > 0, got {val!r}")
        if not (math.isfinite(self.transient) and self.transient >= 0):
            raise ValueError(f"Case.transient: must be finite and >= 0 s, got {self.transient!r}")
        if int(self.dump_every) < 1 or int(self.n_phase) < 1:
            raise ValueError(f"Case.dump_every, Case.n_phase: must be >= 1, got "
                             f"{self.dump_every}, {self.n_phase}")
        if self.base_block < self.dump_every * self.dt:
            raise ValueError(f"Case.base_block: must hold at least one sample "
                             f"({self.dump_every * self.dt} s), got {self.base_block}")

    @property
    def ruleset(self) -> str:
        """'liggghts-3.8' for LIGGGHTS, else softdem's rule set name."""
        return "LIGGGHTS" if self.code == "liggghts" else f"softdem:{self.rules}"

    @property
    def block_samples(self) -> int:
        return max(1, int(round(self.base_block / (self.dump_every * self.dt))))

    def key(self) -> str:
        return hashlib.sha256(json.dumps(dataclasses.asdict(self), sort_keys=True).encode()
                              ).hexdigest()[:16]

    def label(self) -> str:
        r = "" if self.code == "liggghts" else f"-{self.rules}"
        return (f"{self.code}{r}-A{self.amplitude * 1e3:g}mm-f{self.frequency:g}-s{self.seed}"
                f"-{self.key()}")


class BedSeries(Observer):
    """Per sample: time [s], drive phase, the bed's total translational kinetic energy
    sum m |v|^2 / 2 [J] and its centre-of-mass height sum m z / sum m [m]."""

    _state = ("t", "phase", "ek", "zcm")

    def __init__(self):
        self.t, self.phase, self.ek, self.zcm = [], [], [], []

    def observe(self, sample):
        m = np.asarray(sample.m, float)
        v = np.asarray(sample.v)
        self.t.append(float(sample.t))
        self.phase.append(float(sample.phase))
        self.ek.append(float(0.5 * np.sum(m[:, None] * v * v) if m.ndim else
                             0.5 * float(m) * np.sum(v * v)))
        self.zcm.append(float(np.sum(np.broadcast_to(m, (v.shape[0],)) * np.asarray(sample.x)[:, 2])
                              / np.sum(np.broadcast_to(m, (v.shape[0],)))))


def _observers(case, bed):
    return (ProfileObserver(bed.edges(), bed.area, n_phase=case.n_phase,
                            block_samples=case.block_samples, n_blocks=2), BedSeries())


def _path(case, work) -> Path:
    return Path(work) / "cases" / case.label()


def run_case(case: Case, work, *, keep_dump=False, progress=False) -> Path:
    """Run ``case`` unless it is stored already; returns its stem (``.npz`` + ``.json``).

    LIGGGHTS's dump is read into the observers and removed afterwards (``keep_dump`` keeps
    it: ~180 MB per simulated second)."""
    stem = _path(case, work)
    if stem.with_suffix(".json").is_file():
        return stem
    bed = PaperBed(amplitude=case.amplitude, frequency=case.frequency)
    prof, series = _observers(case, bed)
    settled = settle_liggghts(case.seed, dt=case.dt, tsettle=case.tsettle, work=Path(work) / "liggghts")
    w0 = time.perf_counter()
    if case.code == "liggghts":
        lig = run_liggghts(case.amplitude, case.frequency, dt=case.dt, transient=case.transient,
                           duration=case.duration, dump_every=case.dump_every,
                           tsettle=case.tsettle, work=Path(work) / "liggghts", seed=case.seed)
        steps = lig.steps
        if not lig.dump.is_file():
            raise RuntimeError(f"{lig.folder}: the dump was removed before its case was stored; "
                               "remove the folder to rerun it")
        w1 = time.perf_counter()
        for s in lig.samples():
            prof.observe(s)
            series.observe(s)
        info = {"wall_run": lig.info["wall_vibrate"], "wall_read": time.perf_counter() - w1,
                "run": str(lig.folder), "atoms_end": lig.info["atoms_end"]}
    else:
        from .comparison import run_softdem_profile
        from .liggghts import recording_steps
        steps = recording_steps(case.dt, case.transient, case.duration, case.dump_every)
        table, _ = run_softdem_profile(case.amplitude, case.frequency, steps, bed.edges(), dt=case.dt,
                                       n_phase=case.n_phase, progress=progress,
                                       initial=settled.state(),
                                       contact_rules=int(case.rules) if case.rules.isdigit()
                                       else case.rules,
                                       observers=(prof, series))
        info = {"wall_run": time.perf_counter() - w0, "status": table.attrs["status"],
                "ledger_residual_rel": table.attrs["ledger_residual_rel"],
                "options": table.attrs["options"]}
    if len(series.t) != len(steps):
        raise RuntimeError(f"{case.label()}: {len(series.t)} samples observed, {len(steps)} planned")
    info.update({"settled": str(settled.folder), "samples": len(series.t)})
    store_case(stem, case, prof, series, info)
    if case.code == "liggghts" and not keep_dump:
        lig.dump.unlink(missing_ok=True)
    return stem


def store_case(stem, case: Case, prof: ProfileObserver, series: BedSeries, info: dict) -> Path:
    """Write a case's observers (``stem.npz``) and then its configuration and run facts
    (``stem.json``, the mark of a complete case), each atomically."""
    stem = Path(stem)
    arrays = {f"p_{k}": v for k, v in prof.state_dict().items()}
    arrays.update({f"s_{k}": np.asarray(getattr(series, k)) for k in BedSeries._state})
    write_npz(stem.with_suffix(".npz"), **arrays)
    write_json(stem.with_suffix(".json"), {"case": dataclasses.asdict(case), "info": info})
    return stem


@dataclasses.dataclass(frozen=True)
class CaseData:
    """A stored case: its configuration, run facts, series (t, phase, ek, zcm) and the
    profile observer's state (its blocks)."""
    case: Case
    info: dict
    series: dict
    profile: dict

    @property
    def n_base(self) -> int:
        return int(len(self.profile["nsamp"]))


def load_case(stem) -> CaseData:
    stem = Path(stem)
    meta = json.loads(stem.with_suffix(".json").read_text())
    with np.load(stem.with_suffix(".npz")) as z:
        prof = {k[2:]: z[k] for k in z.files if k.startswith("p_")}
        series = {k[2:]: z[k] for k in z.files if k.startswith("s_")}
    return CaseData(Case(**meta["case"]), meta["info"], series, prof)


def _sub_profile(data: CaseData, base_keep, edges, area):
    """A ProfileObserver holding only the base blocks in ``base_keep`` (boolean mask)."""
    p = data.profile
    obs = ProfileObserver(edges, area, n_phase=int(p["n_phase"]), block_samples=int(p["block_samples"]),
                          n_blocks=2)
    sub = dict(p)
    for k in ("blocks", "vol", "local", "nsamp", "t"):
        sub[k] = p[k][base_keep]
    sub["diss"] = np.zeros((0, edges.size - 1))
    idx = np.nonzero(base_keep)[0]
    # the last sample's time only labels the span; the next kept block's start stands for it
    sub["t_last"] = np.array(p["t"][idx[-1] + 1] if idx[-1] + 1 < len(p["t"]) else p["t_last"])
    obs.load_state_dict(sub)
    return obs


def case_estimates(data: CaseData, base_per_block: int) -> dict:
    """Per-run estimates with their block-jackknife SE over blocks of ``base_per_block`` of
    the case's profile blocks: {name: (value, se)}, bed quantities (``QUANTITIES``) as
    floats, profiles (``PROFILE_COLUMNS``, and ``n``) as arrays over all height bins, named
    ``"<column>(z)"``."""
    c = data.case
    bed = PaperBed(amplitude=c.amplitude, frequency=c.frequency)
    edges, nz = bed.edges(), bed.edges().size - 1
    groups = block_groups(data.n_base, base_per_block)
    bs = int(data.profile["block_samples"])
    zcm = np.asarray(data.series["zcm"])
    sample_block = np.arange(zcm.size) // bs

    def est(keep):
        base = np.zeros(data.n_base, dtype=bool)
        for g, k in zip(groups, keep):
            base[g] = k
        obs = _sub_profile(data, base, edges, bed.area)
        bulk = obs.bulk()
        tab = obs.table().reindex(range(nz))
        z = zcm[base[sample_block]]
        vec = [bulk["Ek"], bulk["T"], bulk["T"] / bulk["Ek"], z.mean(), z.std(ddof=1)]
        for col in PROFILE_COLUMNS + ("n",):
            vec.extend(tab[col].to_numpy())
        return np.array(vec, dtype=float)

    full, se = block_jackknife(est, len(groups))
    out = {q: (float(full[i]), float(se[i])) for i, q in enumerate(QUANTITIES)}
    off = len(QUANTITIES)
    for j, col in enumerate(PROFILE_COLUMNS + ("n",)):
        out[col + "(z)"] = (full[off + j * nz: off + (j + 1) * nz],
                            se[off + j * nz: off + (j + 1) * nz])
    return out


def _taus(data: CaseData):
    s = data.series
    dts = np.diff(s["t"])
    dt = float(np.median(dts))
    return (autocorrelation_time(s["ek"], s["phase"], dt),
            autocorrelation_time(s["zcm"], s["phase"], dt))


def _series_block_se(data: CaseData, base_per_block, name="zcm"):
    """Block SE of the mean of a series over blocks of ``base_per_block`` profile blocks
    (NaN when fewer than 2 fit)."""
    x = np.asarray(data.series[name])
    m = base_per_block * int(data.profile["block_samples"])
    nb = x.size // m
    if nb < 2:
        return float("nan")
    bm = x[:nb * m].reshape(nb, m).mean(axis=1)
    return float(bm.std(ddof=1) / math.sqrt(nb))


def _bed_bins(n_a, n_b, fraction=BED_MASS_FRACTION):
    """Bins from the floor up to (and including) the one where the mean of the two codes'
    cumulative number of spheres reaches ``fraction`` of the total."""
    n = 0.5 * (np.nan_to_num(n_a) + np.nan_to_num(n_b))
    cum = np.cumsum(n) / n.sum()
    below = np.concatenate([[0.0], cum[:-1]])
    return below < fraction


def analyse_drive(stems, factor=BLOCK_FACTOR) -> dict:
    """Analysis of one drive's cases (every code, rule set and seed at one A, f).

    Returns {"runs": per-run DataFrame (tau_int of Ek and zcm [s], values and SEs), "bed":
    pooled bed quantities per rule set (DataFrame), "profiles": pooled per-bin DataFrame,
    "compare": per softdem rule set against LIGGGHTS (dict), "block": block length [s]}."""
    datas = [load_case(s) for s in stems]
    if not datas:
        raise ValueError("analyse_drive: no cases")
    drives = {(d.case.amplitude, d.case.frequency) for d in datas}
    if len(drives) != 1:
        raise ValueError(f"analyse_drive: cases of several drives {sorted(drives)}")
    A, f = drives.pop()
    taus = [_taus(d) for d in datas]
    tau_max = max(max(t) for t in taus)
    c0 = datas[0].case
    base_time = c0.block_samples * c0.dump_every * c0.dt     # one profile block [s]
    base_per_block = max(1, int(math.ceil(factor * tau_max / base_time - 1e-9)))
    # too short a run for blocks of factor x tau: two blocks, and the shortfall reported
    short = min(d.n_base for d in datas) // 2
    base_per_block = min(base_per_block, max(short, 1))
    rows, per_set, per_seed = [], {}, {}
    for d, (te, tz) in zip(datas, taus):
        e = case_estimates(d, base_per_block)
        nb = len(block_groups(d.n_base, base_per_block))
        row = {"ruleset": d.case.ruleset, "seed": d.case.seed, "tau_Ek": te, "tau_zcm": tz,
               "blocks": nb, "samples": int(len(d.series["t"])), "wall_run": d.info.get("wall_run")}
        for q in QUANTITIES:
            row[q], row[q + "_se"] = e[q]
        # blocking check: the series' block SE with blocks twice as long, over the chosen
        # ones (near 1 on a plateau; well above 1: the blocks are too short)
        for name in ("ek", "zcm"):
            se1, se2 = (_series_block_se(d, k * base_per_block, name) for k in (1, 2))
            row[f"{name}_se_ratio_2x"] = se2 / se1 if se1 > 0 else float("nan")
        rows.append(row)
        per_set.setdefault(d.case.ruleset, []).append(e)
        per_seed.setdefault(d.case.ruleset, {})[d.case.seed] = e
    runs = pd.DataFrame(rows).sort_values(["ruleset", "seed"]).reset_index(drop=True)
    pooled = {rs: {k: pool([e[k][0] for e in es], [e[k][1] for e in es]) for k in es[0]}
              for rs, es in per_set.items()}
    brow = []
    for rs, p in pooled.items():
        for q in QUANTITIES:
            v = p[q]
            brow.append({"ruleset": rs, "quantity": q, "mean": v.mean, "se_spread": v.se_spread,
                         "se_block": v.se_block, "se": float(v.se), "packings": v.n})
    bedtab = pd.DataFrame(brow)
    bed = PaperBed(amplitude=A, frequency=f)
    edges = bed.edges()
    zmid = 0.5 * (edges[1:] + edges[:-1])
    prof = {"z": zmid}
    for rs, p in pooled.items():
        for col in PROFILE_COLUMNS + ("n",):
            v = p[col + "(z)"]
            prof[f"{col}|{rs}"] = v.mean
            prof[f"{col}_se_spread|{rs}"] = v.se_spread
            prof[f"{col}_se_block|{rs}"] = v.se_block
    compare = {}
    if "LIGGGHTS" in pooled:
        ref = pooled["LIGGGHTS"]
        for rs, p in pooled.items():
            if rs == "LIGGGHTS":
                continue
            cq = {}
            for q in QUANTITIES:
                cq[q] = {"diff": p[q].mean - ref[q].mean,
                         "rel": (p[q].mean - ref[q].mean) / ref[q].mean,
                         "z": float(z_score(p[q], ref[q])),
                         "z_spread": float(z_score(p[q], ref[q], "se_spread")),
                         "z_block": float(z_score(p[q], ref[q], "se_block"))}
            inbed = _bed_bins(p["n(z)"].mean, ref["n(z)"].mean)
            cb = {"bed_bins": int(inbed.sum()),
                  "bed_z_top_d": float(zmid[inbed].max() / bed.diameter)}
            for col in PROFILE_COLUMNS:
                zall = np.asarray(z_score(p[col + "(z)"], ref[col + "(z)"]))
                zz = zall[inbed]
                ok = np.isfinite(zz)
                cb[col] = {"within_2se": float(np.mean(np.abs(zz[ok]) <= 2)) if ok.any() else float("nan"),
                           "bins_judged": int(ok.sum()), "max_abs_z": float(np.nanmax(np.abs(zz)))
                           if ok.any() else float("nan")}
                prof[f"{col}_z|{rs}"] = zall
            prof[f"bed|{rs}"] = inbed
            compare[rs] = {"bed": cq, "bins": cb}
    prof = pd.DataFrame(prof)
    return {"amplitude": A, "frequency": f, "Gamma": bed.Gamma, "runs": runs, "bed": bedtab,
            "profiles": prof, "compare": compare, "block": base_per_block * base_time,
            "tau_max": tau_max, "factor": factor, "pooled": pooled, "per_seed": per_seed,
            "factor_achieved": base_per_block * base_time / tau_max}


def rules_table(analysis) -> pd.DataFrame:
    """The change of bed Ek, T and centre of mass (mean, std) that each ContactRules flag
    alone makes (softdem's default + that flag, against the default), at one drive.

    Paired by packing: per seed the difference of the two runs from the same settled bed,
    its block error sqrt(se_flag^2 + se_default^2); the seeds pooled (``pool``: SE from the
    spread of the differences beside the block SE; ``_se`` the larger)."""
    ps = analysis["per_seed"]
    if "softdem:softdem" not in ps:
        raise ValueError("rules_table: the drive has no run with softdem's default rules")
    base = ps["softdem:softdem"]
    rows = []
    for rs, runs in ps.items():
        if not rs.startswith("softdem:") or rs == "softdem:softdem":
            continue
        seeds = sorted(set(runs) & set(base))
        if not seeds:
            continue
        name = rs.split(":", 1)[1]
        flag = "all five (LIGGGHTS)" if name == "liggghts" else RULE_FLAGS.get(int(name), name)
        row = {"ruleset": rs, "rule": flag, "packings": len(seeds)}
        for q in ("Ek", "zcm", "T", "zcm_std"):
            d = pool([runs[k][q][0] - base[k][q][0] for k in seeds],
                     [math.hypot(runs[k][q][1], base[k][q][1]) for k in seeds])
            ref = float(np.mean([base[k][q][0] for k in seeds]))
            row[f"d{q}"] = d.mean
            row[f"d{q}_rel"] = d.mean / ref
            row[f"{q}_default"] = ref
            row[f"d{q}_se_spread"] = d.se_spread
            row[f"d{q}_se_block"] = d.se_block
            row[f"d{q}_se"] = float(d.se)
            row[f"d{q}_z"] = d.mean / float(d.se)
        rows.append(row)
    return pd.DataFrame(rows)


def plot_drive(analysis, path):
    """Ek(z), T(z), eta(z) of every rule set with pooled errors (the larger SE), z / d."""
    from ..figures import finish_profiles, subplots
    prof = analysis["profiles"]
    sets = list(analysis["pooled"])
    fig, ax = subplots(1, 3, figsize=(13, 5), sharey=True)
    z = prof["z"] / 0.012
    marks = ("o-", "s--", "^:", "v-.", "d-", "x--", "+:", "*-")
    for rs, mk in zip(sets, marks):
        n = prof[f"n|{rs}"]
        show = np.asarray(n > 0.05)
        for a, col in zip(ax, ("Ek", "T", "eta")):
            se = np.fmax(prof[f"{col}_se_spread|{rs}"], prof[f"{col}_se_block|{rs}"])
            a.errorbar(prof[f"{col}|{rs}"][show], z[show], xerr=se[show], fmt=mk, ms=2.5, lw=0.8,
                       label=f"{rs} ({analysis['pooled'][rs]['Ek'].n} packings)")
    ax[0].set_xlabel("Ek [J]")
    ax[1].set_xlabel("T (height-and-phase mean removed) [J]")
    ax[2].set_xlabel("volume fraction eta")
    from matplotlib.ticker import NullFormatter
    for a in ax[:2]:
        a.set_xscale("log")
        a.xaxis.set_minor_formatter(NullFormatter())   # the decades only: labels overlap
    title = (f"softdem vs LIGGGHTS 3.8, A = {analysis['amplitude'] * 1e3:g} mm, "
             f"f = {analysis['frequency']:g} Hz (Gamma = {analysis['Gamma']:.1f}); blocks "
             f"{analysis['block']:.2f} s")
    return finish_profiles(fig, ax, title, path)


def _drive_folder(A, f) -> str:
    return f"A{A * 1e3:g}mm_f{f:g}"


def write_drive(analysis, out) -> Path:
    """Tables (parquet, CSV, JSON) and figure of one drive under ``out/A<A>mm_f<f>/``."""
    folder = Path(out) / _drive_folder(analysis["amplitude"], analysis["frequency"])
    write_table(analysis["runs"], folder / "runs")
    write_table(analysis["bed"], folder / "bed")
    prof = analysis["profiles"].copy()
    prof.columns = [c.replace("|", "__").replace(":", "_") for c in prof.columns]
    write_table(prof, folder / "profiles")
    write_json(folder / "summary.json", {
        "amplitude": analysis["amplitude"], "frequency": analysis["frequency"],
        "Gamma": analysis["Gamma"], "block_seconds": analysis["block"],
        "tau_max_seconds": analysis["tau_max"], "block_factor": analysis["factor"],
        "block_factor_achieved": analysis["factor_achieved"],
        "compare": analysis["compare"]})
    if any(rs.startswith("softdem:") and rs != "softdem:softdem" and rs != "softdem:liggghts"
           for rs in analysis["pooled"]) and "softdem:softdem" in analysis["pooled"]:
        write_table(rules_table(analysis), folder / "rules")
    try:
        plot_drive(analysis, folder / "profiles.png")
    except ImportError as exc:
        print(f"  no figure: {exc}")
    return folder


def format_drive(analysis) -> str:
    """The drive's pooled bed table and bin fractions as Markdown."""
    bed = analysis["bed"]
    lines = [f"### A = {analysis['amplitude'] * 1e3:g} mm, f = {analysis['frequency']:g} Hz "
             f"(Gamma = {analysis['Gamma']:.1f}); blocks {analysis['block']:.2f} s "
             f"= {analysis['factor_achieved']:.1f} x max tau_int {analysis['tau_max']:.3f} s", "",
             "| rule set | packings | " + " | ".join(QUANTITIES) + " |",
             "|---|---|" + "---|" * len(QUANTITIES)]
    scale = {"Ek": 1e6, "T": 1e6, "T_over_Ek": 1.0, "zcm": 1e3, "zcm_std": 1e3}
    for rs in analysis["pooled"]:
        cells = []
        for q in QUANTITIES:
            r = bed[(bed.ruleset == rs) & (bed.quantity == q)].iloc[0]
            s = scale[q]
            cell = f"{r['mean'] * s:.4g} +- {r.se_spread * s:.2g} / {r.se_block * s:.2g}"
            if rs in analysis["compare"]:
                cell += f" ({analysis['compare'][rs]['bed'][q]['z']:+.1f} SE)"
            cells.append(cell)
        lines.append(f"| {rs} | {analysis['pooled'][rs]['Ek'].n} | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("Units: Ek, T in uJ; zcm, zcm_std in mm; +- SE from the packings' spread / "
                 "from the blocks; (z against LIGGGHTS with the larger SE of each side).")
    for rs, c in analysis["compare"].items():
        b = c["bins"]
        lines.append(f"- {rs}: bed bins {b['bed_bins']} (to {b['bed_z_top_d']:.1f} d): within 2 SE "
                     + ", ".join(f"{col} {100 * b[col]['within_2se']:.0f}% (max |z| "
                                 f"{b[col]['max_abs_z']:.1f})" for col in PROFILE_COLUMNS))
    return "\n".join(lines)


def format_rules(table: pd.DataFrame) -> str:
    """``rules_table`` as Markdown: the change of bed Ek [%] and centre of mass [mm] with SE."""
    lines = ["| rule (softdem default + it) | packings | bed Ek change | centre of mass change |"
             " T change | zcm std change |", "|---|---|---|---|---|---|"]
    for _, r in table.iterrows():
        lines.append(
            f"| {r['rule']} | {r['packings']} | {100 * r['dEk_rel']:+.1f}% +- "
            f"{100 * r['dEk_se_spread'] / r['Ek_default']:.1f}% / "
            f"{100 * r['dEk_se_block'] / r['Ek_default']:.1f}% ({r['dEk_z']:+.1f} SE) | "
            f"{1e3 * r['dzcm']:+.2f} +- {1e3 * r['dzcm_se_spread']:.2f} / "
            f"{1e3 * r['dzcm_se_block']:.2f} mm ({r['dzcm_z']:+.1f} SE) | "
            f"{100 * r['dT_rel']:+.1f}% ({r['dT_z']:+.1f} SE) | "
            f"{1e3 * r['dzcm_std']:+.2f} mm ({r['dzcm_std_z']:+.1f} SE) |")
    return "\n".join(lines)


def _drives(text):
    out = []
    for item in text.split(","):
        a, f = item.split(":")
        out.append((float(a) * 1e-3, float(f)))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m studies peer liggghts --grid", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--drives", default="2:20,1:70,1:100", help="A[mm]:f[Hz],... (default %(default)s)")
    p.add_argument("--seeds", type=int, default=3, help=f"packings, the first of {PACKING_SEEDS}")
    p.add_argument("--rules", default="softdem,liggghts",
                   help="softdem's rule sets: softdem, liggghts or flag integers 0-31, comma separated")
    p.add_argument("--transient", type=float, default=1.0, help="transient [s]")
    p.add_argument("--duration", type=float, default=4.0, help="recording window [s]")
    p.add_argument("--dt", type=float, default=1e-5, help="time step [s]")
    p.add_argument("--tsettle", type=float, default=1.5, help="LIGGGHTS settling time [s]")
    p.add_argument("--work", default="studies_out/peer_grid", help="cases and LIGGGHTS runs")
    p.add_argument("--out", default="studies_out/peer_liggghts", help="tables and figures")
    p.add_argument("--analyse-only", action="store_true", help="run nothing; analyse the stored cases")
    p.add_argument("--no-liggghts", action="store_true", help="run softdem cases only")
    a = p.parse_args(argv)
    if not 1 <= a.seeds <= len(PACKING_SEEDS):
        raise SystemExit(f"--seeds: must be 1-{len(PACKING_SEEDS)}, got {a.seeds}")
    drives = _drives(a.drives)
    rules = [r.strip() for r in a.rules.split(",") if r.strip()]
    kw = dict(transient=a.transient, duration=a.duration, dt=a.dt, tsettle=a.tsettle)
    cases = []
    for seed in PACKING_SEEDS[:a.seeds]:
        for A, f in drives:
            if not a.no_liggghts:
                cases.append(Case("liggghts", A, f, seed, **kw))
            cases.extend(Case("softdem", A, f, seed, rules=r, **kw) for r in rules)
    if not a.analyse_only:
        for i, c in enumerate(cases):
            if _path(c, a.work).with_suffix(".json").is_file():
                continue
            w0 = time.perf_counter()
            print(f"[{i + 1}/{len(cases)}] {c.label()} ...", flush=True)
            try:
                run_case(c, a.work)
            except LiggghtsMissing as exc:
                print(f"peer liggghts --grid: {exc}")
                return 2
            print(f"[{i + 1}/{len(cases)}] {c.label()}: {time.perf_counter() - w0:.0f} s", flush=True)
    for A, f in drives:
        stems = sorted(s.with_suffix("") for s in (Path(a.work) / "cases").glob(
            f"*-A{A * 1e3:g}mm-f{f:g}-*.json"))
        stems = [s for s in stems if _matches(load_case(s).case, kw)]
        if not stems:
            continue
        an = analyse_drive(stems)
        write_drive(an, a.out)
        print(format_drive(an))
        if "rules" in [x.stem for x in (Path(a.out) / _drive_folder(A, f)).glob("*.csv")]:
            print(format_rules(rules_table(an)))
    return 0


def _matches(case, kw):
    return all(getattr(case, k) == v for k, v in kw.items())

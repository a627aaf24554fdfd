"""softdem against LIGGGHTS on the paper bed: same scene, same sample times, one observer.

``compare_liggghts`` runs LIGGGHTS (``studies.peers.liggghts``) and softdem on the same scene
with the settings that match the deck (``softdem_equivalent``, ``SOFTDEM_LIGGGHTS_OPTIONS``:
G = E / (2 (1 + nu)), Hertz normal force with unclamped damping 2 sqrt(5/6) |beta| sqrt(S m*),
tangential damping, velocity Verlet at the same dt, skin 0.002 m), sampled at the same time
steps as the dump, and returns the per-bin table of eta, Ek, T of both codes, their difference
and z = (ours - peer) / sqrt(se_ours^2 + se_peer^2) in combined block standard errors, with a
summary (centre-of-mass height, mean eta in the dense region where the codes' mean eta is at
least ``DENSE_ETA``, largest |z|). The model differences that remain and what the comparison
measured: ``docs/peers.md``.

``python -m studies peer liggghts [--amplitude 0.001 --frequency 100 --transient 0.5
--duration 1.0 --out DIR]``: one drive, one packing. ``python -m studies peer liggghts --grid
...``: drives x packings x rule sets with pooled errors (``studies.peers.ensemble``).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ..bed import PaperBed
from ..lab.driver import RunStatus, run
from ..lab.fields import ProfileObserver
from ..lab.observers import Observer
from ..lab.protocol import residual_rel
from ..lab.storage import write_json, write_table
from .liggghts import LiggghtsMissing, liggghts_settled_state, run_liggghts

__all__ = ["CentreOfMass", "softdem_equivalent", "SOFTDEM_LIGGGHTS_OPTIONS", "DENSE_ETA",
           "profile_from_samples", "run_softdem_profile", "compare_tables", "summarise",
           "compare_liggghts", "plot_comparison", "main"]

#: bins whose mean eta over the two codes is at least this form the "dense region"
DENSE_ETA = 0.5
#: softdem's options that match the deck; dt is set per run
SOFTDEM_LIGGGHTS_OPTIONS = dict(skin=0.002, damping="standard", normal_clamp=False)
CODES = ("softdem", "liggghts")
COLUMNS = ("eta", "Ek", "T")


class CentreOfMass(Observer):
    """Observer of the bed's centre-of-mass height [m] (mass weighted), with a block SE."""

    def __init__(self, block_samples=50):
        self.block_samples = int(block_samples)
        self.values: list = []

    def observe(self, sample):
        m = np.asarray(sample.m, float)
        self.values.append(float(np.sum(m * np.asarray(sample.x)[:, 2]) / np.sum(m)))

    _state = ("values",)

    def result(self, n_blocks=10):
        """(mean, block-averaged standard error) [m]."""
        v = np.array(self.values)
        nb = max(1, v.size // self.block_samples)
        blocks = [b.mean() for b in np.array_split(v[: nb * self.block_samples], nb)] if nb else []
        groups = [np.mean(g) for g in np.array_split(np.array(blocks), min(n_blocks, nb))] \
            if nb >= 2 else []
        se = float(np.std(groups, ddof=1) / np.sqrt(len(groups))) if len(groups) >= 2 else float("nan")
        return float(v.mean()), se


def softdem_equivalent(amplitude=0.001, frequency=100.0, floor_restitution=1.0):
    """The softdem Scene of the LIGGGHTS deck: the paper bed with G = E / (2 (1 + nu)) = 4e7 Pa
    for the spheres and the floor (``PaperBed`` keeps the printed 1e8 Pa)."""
    import softdem
    ref = PaperBed(amplitude=amplitude, frequency=frequency,
                   floor_restitution=floor_restitution).softdem_scene()
    mat = dataclasses.replace(ref.material, shear_modulus=None)
    fmat = softdem.Material(youngs_modulus=ref.floor_material.youngs_modulus,
                            poisson_ratio=ref.floor_material.poisson_ratio, shear_modulus=None,
                            restitution=ref.floor_material.restitution,
                            friction=ref.floor_material.friction)
    return dataclasses.replace(ref, material=mat,
                               floor=dataclasses.replace(ref.floor, material=fmat))


def profile_from_samples(samples, edges, area, n_phase=8, block_samples=50, n_blocks=10):
    """Profile table (``studies.fields``) and centre-of-mass observer of an iterable of Samples."""
    obs = ProfileObserver(edges, area, n_phase=n_phase, block_samples=block_samples,
                          n_blocks=n_blocks)
    com = CentreOfMass(block_samples)
    for s in samples:
        obs.observe(s)
        com.observe(s)
    table = obs.table()
    table.attrs["bulk"] = obs.bulk()
    return table, com


def run_softdem_profile(amplitude, frequency, steps, edges, *, dt=1e-5, n_phase=8,
                        block_samples=50, n_blocks=10, threads=1, progress=True,
                        floor_restitution=1.0, initial=None, contact_rules="softdem",
                        observers=()):
    """softdem on the deck's scene (``softdem_equivalent``, ``SOFTDEM_LIGGGHTS_OPTIONS``) at
    t = 0, sampled at ``steps * dt`` (the dump's time steps). ``initial``: (x, v, w) arrays of
    the bed to start from, without contact history (e.g. ``liggghts_settled_state``); None:
    the shipped settled bed ``softdem.PAPER_BED_SETTLED`` with its history. ``contact_rules``:
    softdem's rules (default) or LIGGGHTS 3.8's (``softdem.ContactRules``, one flag per rule).
    ``observers``: further observers fed the same samples."""
    import softdem
    scene = softdem_equivalent(amplitude, frequency, floor_restitution)
    if initial is None:
        state = softdem.State.load(softdem.PAPER_BED_SETTLED)
    else:
        x0, v0, w0_ = initial
        state = softdem.State.from_arrays(scene, x=x0, v=v0, w=w0_)
    opts = softdem.Options(dt=dt, overlap_bound=0.25, threads=threads, contact_rules=contact_rules,
                           **SOFTDEM_LIGGGHTS_OPTIONS)
    sim = softdem.Simulation(scene, state, opts)
    steps = np.asarray(steps, dtype=np.int64)
    k = int(steps[1] - steps[0])
    if np.any(np.diff(steps) != k):
        raise ValueError("steps: must be evenly spaced")
    obs = ProfileObserver(edges, scene.box.lx * scene.box.ly, n_phase=n_phase,
                          block_samples=block_samples, n_blocks=n_blocks)
    com = CentreOfMass(block_samples)
    w0 = time.perf_counter()
    res = run(sim, (int(steps[-1]) + 1) * dt, sample_interval=k * dt,
              first_sample=int(steps[0]) * dt, observers=[obs, com, *observers], progress=progress,
              description=f"softdem A={amplitude:g} f={frequency:g}")
    if res.samples != steps.size:
        raise RuntimeError(f"softdem: {res.samples} samples taken, {steps.size} planned ({res.message})")
    table = obs.table()
    led = res.simulation.ledger
    table.attrs.update({"bulk": obs.bulk(), "status": RunStatus(res.status).name,
                        "wall_seconds": time.perf_counter() - w0,
                        "ledger_residual_rel": residual_rel(led),
                        "options": {k_: v for k_, v in opts.to_dict().items()
                                    if k_ != "dissipation_edges"},
                        "scene": scene.to_dict()})
    return table, com


# ------------------------------------------------------------------ comparison
def compare_tables(ours: pd.DataFrame, peer: pd.DataFrame, names=CODES, columns=COLUMNS):
    """Per-bin table: for each column c, ``c_<name>`` and ``c_se_<name>`` of both codes,
    ``c_diff`` (first minus second) and ``c_z`` = diff / sqrt(se_1^2 + se_2^2).

    The two tables must come from the same bins (their ``z`` agree where both have rows); the
    shorter is padded with NaN (a bin above one code's highest sphere)."""
    n = max(len(ours), len(peer))
    a, b = ours.reindex(range(n)), peer.reindex(range(n))
    za, zb = a["z"].to_numpy(), b["z"].to_numpy()
    both = np.isfinite(za) & np.isfinite(zb)
    if not np.allclose(za[both], zb[both], rtol=0, atol=1e-12):
        raise ValueError("compare_tables: the two profiles use different height bins")
    z = np.where(np.isfinite(za), za, zb)
    out = pd.DataFrame({"z": z})
    for c in columns:
        out[f"{c}_{names[0]}"] = a[c].to_numpy()
        out[f"{c}_{names[1]}"] = b[c].to_numpy()
    for c in columns:
        diff = a[c].to_numpy() - b[c].to_numpy()
        se = np.hypot(a[f"{c}_se"].to_numpy(), b[f"{c}_se"].to_numpy())
        out[f"{c}_diff"] = diff
        with np.errstate(invalid="ignore", divide="ignore"):
            out[f"{c}_z"] = np.where(se > 0, diff / se, np.nan)
    for c in columns:
        out[f"{c}_se_{names[0]}"] = a[f"{c}_se"].to_numpy()
        out[f"{c}_se_{names[1]}"] = b[f"{c}_se"].to_numpy()
    return out


def summarise(table: pd.DataFrame, com: dict, names=CODES, columns=COLUMNS, dense_eta=DENSE_ETA,
              diameter=0.012) -> dict:
    """Summary of a ``compare_tables`` table: centre-of-mass heights (``com``: name -> (mean,
    se) [m]), the dense region (mean eta of the two codes >= ``dense_eta``), mean eta there,
    largest |z| per column (everywhere and in the dense region) and the fraction of dense
    bins within 2 standard errors."""
    eta_mean = 0.5 * (table[f"eta_{names[0]}"] + table[f"eta_{names[1]}"])
    dense = (eta_mean >= dense_eta).to_numpy()
    out = {"dense_eta": dense_eta, "dense_bins": int(dense.sum())}
    if dense.any():
        zd = table["z"].to_numpy()[dense]
        out["dense_z_range"] = [float(zd.min()), float(zd.max())]
        out["dense_z_range_d"] = [float(zd.min() / diameter), float(zd.max() / diameter)]
    (m0, s0), (m1, s1) = com[names[0]], com[names[1]]
    out["zcm"] = {names[0]: m0, names[1]: m1, f"se_{names[0]}": s0, f"se_{names[1]}": s1,
                  "diff": m0 - m1, "z": (m0 - m1) / math.hypot(s0, s1) if math.hypot(s0, s1) > 0
                  else float("nan")}
    out["eta_dense_mean"] = {n: float(table.loc[dense, f"eta_{n}"].mean()) for n in names}
    out["max_abs_z"], out["max_abs_z_dense"], out["within_2se_dense"] = {}, {}, {}
    for c in columns:
        zc = table[f"{c}_z"].abs()
        out["max_abs_z"][c] = float(zc.max()) if zc.notna().any() else float("nan")
        zdn = zc[dense]
        out["max_abs_z_dense"][c] = float(zdn.max()) if zdn.notna().any() else float("nan")
        out["within_2se_dense"][c] = float((zdn <= 2).mean()) if dense.any() else float("nan")
    return out


def compare_liggghts(amplitude=0.001, frequency=100.0, *, transient=0.5, duration=1.0, dt=1e-5,
                     dump_every=97, tsettle=1.5, n_phase=8, block_time=0.05, n_blocks=10,
                     work="studies_out/peers", threads=1, progress=True, reuse=True,
                     start="liggghts", contact_rules="softdem"):
    """LIGGGHTS and softdem on the same scene and the same sample times; returns
    ``(comparison table, summary dict, {name: profile table})``.

    Both run ``transient`` [s] from a settled bed at rest, then record ``duration`` [s] with a
    sample every ``dump_every`` steps of ``dt`` [s] (97 x 1e-5 s: 0.97 ms, not commensurate
    with the drive period, so the samples sweep its phase); the standard errors come from
    blocks of ``block_time`` [s] merged into ``n_blocks`` groups. Bins: d/2 from the floor's
    lowest position (``PaperBed.edges``). ``start``: "liggghts" (default) starts softdem
    from LIGGGHTS's settled bed (same positions, at rest, no contact history), "shipped" from
    ``softdem.PAPER_BED_SETTLED`` (softdem's own packing). ``contact_rules``: softdem's
    (``Options.contact_rules``: "softdem", "liggghts" or flags of ``softdem.ContactRules``).
    """
    if start not in ("liggghts", "shipped"):
        raise ValueError(f"start: must be 'liggghts' or 'shipped', got {start!r}")
    bed = PaperBed(amplitude=amplitude, frequency=frequency)
    edges = bed.edges()
    block = max(1, int(round(block_time / (dump_every * dt))))
    lig = run_liggghts(amplitude, frequency, dt=dt, transient=transient, duration=duration,
                       dump_every=dump_every, tsettle=tsettle, work=work, reuse=reuse)
    w0 = time.perf_counter()
    t_lig, com_lig = profile_from_samples(lig.samples(), edges, bed.area, n_phase=n_phase,
                                          block_samples=block, n_blocks=n_blocks)
    t_lig.attrs.update({"engine": "liggghts", "run": str(lig.folder), "config": lig.config,
                        "info": lig.info, "parse_seconds": time.perf_counter() - w0})
    initial = liggghts_settled_state(lig) if start == "liggghts" else None
    t_sd, com_sd = run_softdem_profile(amplitude, frequency, lig.steps, edges, dt=dt,
                                       n_phase=n_phase, block_samples=block, n_blocks=n_blocks,
                                       threads=threads, progress=progress, initial=initial,
                                       contact_rules=contact_rules)
    t_sd.attrs.update({"engine": "softdem", "start": start})
    table = compare_tables(t_sd, t_lig)
    summary = summarise(table, {"softdem": com_sd.result(n_blocks), "liggghts": com_lig.result(n_blocks)},
                        diameter=bed.diameter)
    summary.update({"amplitude": amplitude, "frequency": frequency, "Gamma": bed.Gamma,
                    "dt": dt, "transient": transient, "duration": duration,
                    "dump_every": dump_every, "samples": int(len(lig.steps)),
                    "block_samples": block, "n_blocks": n_blocks, "n_phase": n_phase,
                    "bulk": {"softdem": t_sd.attrs["bulk"], "liggghts": t_lig.attrs["bulk"]},
                    "softdem_ledger_residual_rel": t_sd.attrs["ledger_residual_rel"],
                    "wall": {"softdem": t_sd.attrs["wall_seconds"], **{
                        f"liggghts_{k}": v for k, v in lig.info.items() if k.startswith("wall")}},
                    "liggghts_run": str(lig.folder), "start": start})
    table.attrs.update({"summary": summary})
    return table, summary, {"softdem": t_sd, "liggghts": t_lig}


def plot_comparison(profiles: dict, path, title=""):
    """eta(z) and T(z) of both codes with their standard errors, z in units of d (PNG)."""
    from ..figures import finish_profiles, subplots
    fig, ax = subplots(1, 2, figsize=(10, 4.8), sharey=True)
    for (name, t), mk in zip(profiles.items(), ("o-", "s--")):
        z = t["z"] / 0.012
        ax[0].errorbar(t["eta"], z, xerr=t["eta_se"], fmt=mk, ms=3, label=name)
        ax[1].errorbar(t["T"], z, xerr=t["T_se"], fmt=mk, ms=3, label=name)
    ax[0].set_xlabel("volume fraction eta")
    ax[1].set_xlabel("T (height-and-phase mean removed) [J]")
    ax[1].set_xscale("log")
    return finish_profiles(fig, ax, title, path)


def _jsonable(d):
    return json.loads(json.dumps(d, default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o)))


def main(argv=None) -> int:
    import sys
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--grid" in argv:          # drives x packings x rule sets (studies.peers.ensemble)
        from .ensemble import main as grid_main
        rest = [a for a in argv if a != "--grid"]
        if not rest or rest[0] != "liggghts":
            raise SystemExit("usage: python -m studies peer liggghts --grid [options]")
        return grid_main(rest[1:])
    p = argparse.ArgumentParser(prog="python -m studies peer", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("code", choices=["liggghts"], help="the peer code")
    p.add_argument("--amplitude", type=float, default=0.001, help="A [m]")
    p.add_argument("--frequency", type=float, default=100.0, help="f [Hz]")
    p.add_argument("--transient", type=float, default=0.5, help="transient [s]")
    p.add_argument("--duration", type=float, default=1.0, help="recording window [s]")
    p.add_argument("--dt", type=float, default=1e-5, help="time step of both codes [s]")
    p.add_argument("--dump-every", type=int, default=97, help="steps between samples")
    p.add_argument("--tsettle", type=float, default=1.5, help="LIGGGHTS settling time [s]")
    p.add_argument("--threads", type=int, default=1, help="softdem threads")
    p.add_argument("--out", default="studies_out/peer_liggghts", help="output folder")
    p.add_argument("--work", default=None, help="LIGGGHTS run folder (default OUT/runs)")
    p.add_argument("--rerun", action="store_true", help="do not reuse a finished LIGGGHTS run")
    p.add_argument("--start", choices=["liggghts", "shipped"], default="liggghts",
                   help="softdem's initial bed: LIGGGHTS's settled bed (default) or softdem's own")
    p.add_argument("--contact-rules", default="softdem",
                   help="softdem's contact rules: softdem (default), liggghts (LIGGGHTS 3.8's five "
                        "rules, softdem.ContactRules), or an integer of their flags 0-31")
    a = p.parse_args(argv)
    out = Path(a.out)
    try:
        table, summary, profiles = compare_liggghts(
            a.amplitude, a.frequency, transient=a.transient, duration=a.duration, dt=a.dt,
            dump_every=a.dump_every, tsettle=a.tsettle, threads=a.threads,
            work=a.work or out / "runs", reuse=not a.rerun, start=a.start,
            contact_rules=int(a.contact_rules) if a.contact_rules.isdigit() else a.contact_rules)
    except LiggghtsMissing as exc:
        print(f"peer liggghts: {exc}")
        return 2
    from ..lab.cache import versions
    table.attrs["versions"] = versions()
    write_table(table, out / "comparison")
    for name, t in profiles.items():
        write_table(t, out / f"profile_{name}")
    write_json(out / "summary.json", _jsonable(summary))
    s = summary
    print(f"softdem vs LIGGGHTS 3.8, paper bed (G = 4e7 Pa), A = {a.amplitude * 1e3:g} mm, "
          f"f = {a.frequency:g} Hz, Gamma = {s['Gamma']:.2f}; transient {a.transient:g} s, "
          f"{s['samples']} samples over {a.duration:g} s, SE from {s['n_blocks']} groups; "
          f"softdem started from {'LIGGGHTS' if a.start == 'liggghts' else 'its own'} settled bed")
    zc = s["zcm"]
    print(f"  centre of mass: softdem {zc['softdem'] * 1e3:.2f} +- {zc['se_softdem'] * 1e3:.2f} mm, "
          f"LIGGGHTS {zc['liggghts'] * 1e3:.2f} +- {zc['se_liggghts'] * 1e3:.2f} mm "
          f"(diff {zc['diff'] * 1e3:+.2f} mm, {zc['z']:+.1f} SE)")
    if s["dense_bins"]:
        lo, hi = s["dense_z_range_d"]
        print(f"  dense region (mean eta >= {s['dense_eta']}): {s['dense_bins']} bins, "
              f"z = {lo:.2f}-{hi:.2f} d; mean eta softdem {s['eta_dense_mean']['softdem']:.4f}, "
              f"LIGGGHTS {s['eta_dense_mean']['liggghts']:.4f}")
    for c in COLUMNS:
        print(f"  {c:3s}: max |z| {s['max_abs_z'][c]:.1f} (dense region {s['max_abs_z_dense'][c]:.1f}; "
              f"{100 * s['within_2se_dense'][c]:.0f}% of dense bins within 2 SE)")
    b = s["bulk"]
    print(f"  bulk T/Ek: softdem {b['softdem']['T'] / b['softdem']['Ek']:.3f}, "
          f"LIGGGHTS {b['liggghts']['T'] / b['liggghts']['Ek']:.3f}; bulk T [J]: softdem "
          f"{b['softdem']['T']:.3e}, LIGGGHTS {b['liggghts']['T']:.3e}")
    cols = ["z"] + [f"{c}_{n}" for c in COLUMNS for n in CODES] + [f"{c}_z" for c in COLUMNS]
    show = table[cols].copy()
    show.insert(1, "z/d", show["z"] / 0.012)
    with pd.option_context("display.width", 200, "display.max_rows", 200):
        print(show.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    try:
        plot_comparison(profiles, out / "comparison.png",
                        title=f"softdem vs LIGGGHTS, A = {a.amplitude * 1e3:g} mm, "
                              f"f = {a.frequency:g} Hz")
    except ImportError as exc:   # matplotlib missing: the tables are written
        print(f"  no figure: {exc}")
    print(f"  written under {out}/")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

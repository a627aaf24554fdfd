"""The main job: the paper bed at 1 mm / 100 Hz, a short real run, its profile table and a PNG.

Starts from the shipped settled bed, runs softdem (the paper's model; ``--engine ed_bed`` for
the event-driven engine) for a short transient and statistics window, solves the kinetic
theory of the same bed, prints the profile table and writes under ``--out``:
``profile.parquet/.csv/.json`` (attrs: bed, engine, options, durations, wall time, ledger
residual, versions), ``kinetic.*`` and ``profiles.png``.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import pandas as pd

from ..bed import PaperBed
from ..lab.cache import versions
from ..figures import plot_profiles
from ..lab.measurement import run_profile
from ..lab.storage import write_json, write_table

__all__ = ["quick", "main"]


def quick_closure():
    """The quick study's closure set: ``dense`` with the exact phase-averaged floor flux (the
    paper bed's A omega / sqrt(T0/m) ~ 1.7 is beyond the small-amplitude flux)."""
    import kinetic
    return dataclasses.replace(kinetic.get_closure("dense"), floor_flux="exact")


def quick(out="studies_out/quick", engine="softdem", amplitude=0.001, frequency=100.0,
          duration=0.6, transient=0.4, progress=True):
    """Run the quick study; returns ``(profile table, kinetic table or None)``.

    A run interrupted by Ctrl-C in its statistics window returns its partial table
    (``attrs['status'] == 'INTERRUPTED'``) written as ``profile.partial.*``, leaving a finished
    result in ``out`` as it was; interrupted in its transient it raises KeyboardInterrupt and
    writes nothing.
    """
    out = Path(out)
    bed = PaperBed(amplitude=amplitude, frequency=frequency)
    table = run_profile(bed, engine=engine, duration=duration, transient=transient,
                        progress=progress)
    table.attrs["versions"] = versions()
    if table.attrs["status"] != "FINISHED":
        write_table(table, out / "profile.partial")
        return table, None
    write_table(table, out / "profile")
    kin = None
    try:
        import kinetic
        kin = kinetic.solve(**bed.kinetic_inputs(), closure=quick_closure())
        write_table(kin, out / "kinetic")
    except Exception as exc:  # the quick study still reports the particles' profile
        print(f"kinetic theory: {type(exc).__name__}: {exc}")
    plot_profiles({engine: table}, out / "profiles.png",
                  kinetic={"dense": kin} if kin is not None and "T" in kin else None,
                  title=f"paper bed, A = {amplitude * 1e3:g} mm, f = {frequency:g} Hz, "
                        f"Gamma = {bed.Gamma:.2f}, {engine}")
    write_json(out / "config.json", {"bed": bed.to_dict(), "engine": engine, "duration": duration,
                                     "transient": transient, "versions": versions()})
    (out / "profile.partial.parquet").unlink(missing_ok=True)
    for ext in (".csv", ".json"):
        (out / f"profile.partial{ext}").unlink(missing_ok=True)
    return table, kin


#: exit status of a run stopped by Ctrl-C (128 + SIGINT, as a shell reports it)
EXIT_INTERRUPTED = 130


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m studies quick", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="studies_out/quick", help="output folder (default: %(default)s)")
    p.add_argument("--engine", default="softdem", choices=["softdem", "ed_bed"],
                   help="particle engine (default: %(default)s)")
    p.add_argument("--amplitude", type=float, default=0.001, help="A [m] (default: %(default)s)")
    p.add_argument("--frequency", type=float, default=100.0, help="f [Hz] (default: %(default)s)")
    p.add_argument("--duration", type=float, default=0.6, help="statistics window [s] (default: %(default)s)")
    p.add_argument("--transient", type=float, default=0.4, help="transient [s] (default: %(default)s)")
    a = p.parse_args(argv)
    try:
        table, kin = quick(a.out, a.engine, a.amplitude, a.frequency, a.duration, a.transient)
    except KeyboardInterrupt as exc:
        print(f"\ninterrupted during the transient ({exc or 'Ctrl-C'}): nothing written; "
              f"what {a.out}/ held is unchanged", file=sys.stderr)
        return EXIT_INTERRUPTED
    if table.attrs["status"] != "FINISHED":
        print(f"\ninterrupted: {table.attrs['message']}; the partial profile is written as "
              f"{a.out}/profile.partial.*, a finished profile.* there is unchanged",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    with pd.option_context("display.max_rows", 200, "display.width", 200, "display.max_columns", 20,
                           "display.float_format", "{:.4g}".format):
        print(table[["z", "n", "eta", "Ek", "T", "T_time", "T_local", "gamma", "Ek_se", "T_se"]])
    at = table.attrs
    print(f"\n{at['engine']}: {at['duration']:.3g} s of statistics after {at['transient']:.3g} s, "
          f"wall {at['wall_seconds']:.1f} s, ledger residual {at['ledger_residual_rel']:.2e} "
          f"of the energy that flowed; bed averages (particle-weighted over all heights) "
          + ", ".join(f"{k} {float(v):.3g} J" for k, v in at["bulk"].items()))
    if kin is not None:
        st = kin.attrs["status"]
        print(f"kinetic theory (closure 'dense', exact floor flux): {getattr(st, 'name', st)}: "
              f"{kin.attrs['message']}")
    files = sorted(f.name for f in Path(a.out).iterdir() if f.is_file())
    print(f"written to {a.out}/: {', '.join(files)}")
    return 0

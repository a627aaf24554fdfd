"""The driver that every run needs, written once for both particle engines.

``run`` advances a stepping ``Simulation`` (softdem or ed_bed; README "stepping protocol") to
each sample time in turn, hands the sample to the observers, records the ledger, updates a tqdm
bar, writes checkpoints when due, enforces a wall-time bound, and stops cleanly on Ctrl-C,
keeping what was measured: the way ``scipy.integrate.solve_ivp`` drives any ``OdeSolver``.

Checkpoints: a folder holding ``ckpt-<k>/engine.npz`` (the engine's own ``save``) and
``ckpt-<k>/driver.npz`` (observers' raw moments, the ledger series, the sample counter), and a
file ``current`` naming the complete one, replaced atomically after both are written; a run
killed at any moment resumes from the last complete checkpoint. Sample times are
``first_sample + k * sample_interval`` computed from the integer k, so a resumed run samples at
exactly the same times and, the engines' ``save``/``load`` being exact, continues bit-identically.
"""
from __future__ import annotations

import dataclasses
import os
import shutil
import signal
import threading
import time
import uuid
from enum import IntEnum
from pathlib import Path

import numpy as np
import pandas as pd

from .storage import atomic_path, write_npz

__all__ = ["run", "Run", "RunStatus"]


class RunStatus(IntEnum):
    FINISHED = 0
    INTERRUPTED = 1      # Ctrl-C: what was measured is kept (and checkpointed)
    WALL_LIMIT = 2       # the wall-time bound was hit before t_end


@dataclasses.dataclass(frozen=True)
class Run:
    """The result of one driven run."""
    status: RunStatus
    message: str
    simulation: object
    observers: tuple
    ledger: pd.DataFrame          # ledger at each sample, one row per sample
    samples: int
    t_start: float
    t_end: float
    wall_seconds: float

    @property
    def success(self) -> bool:
        return self.status == RunStatus.FINISHED


def _sample_count(first, interval, t_end):
    """Number of sample times first + k interval in the half-open window [first, t_end)."""
    if t_end <= first:
        return 0
    return int(np.ceil((t_end - first) / interval - 1e-9))


def _save_checkpoint(folder: Path, sim, observers, k, rows, plan):
    folder.mkdir(parents=True, exist_ok=True)
    # a new folder for every write: the one ``current`` names is never touched before
    # ``current`` names its successor
    sub = folder / f"ckpt-{k:09d}-{uuid.uuid4().hex[:8]}"
    sub.mkdir()
    sim.save(sub / "engine.npz")
    arrays = {"k": np.array(k, dtype=np.int64), "plan": np.array(plan)}
    for i, obs in enumerate(observers):
        for key, val in obs.state_dict().items():
            arrays[f"obs{i}__{key}"] = np.asarray(val)
    if rows:
        keys = sorted(rows[0])
        arrays["ledger_keys"] = np.array(keys)
        arrays["ledger_rows"] = np.array([[float(r[key]) for key in keys] for r in rows])
    write_npz(sub / "driver.npz", **arrays)
    with atomic_path(folder / "current") as tmp:
        tmp.write_text(sub.name)
    for old in folder.glob("ckpt-*"):
        if old.name != sub.name:
            shutil.rmtree(old, ignore_errors=True)


def _load_checkpoint(folder: Path, sim_type, observers, plan):
    name = (folder / "current").read_text().strip()
    sub = folder / name
    with np.load(sub / "driver.npz", allow_pickle=False) as d:
        saved = str(d["plan"])
        if saved != plan:
            raise ValueError(f"checkpoint {folder}: it was written by another run ({saved}); "
                             f"this run is ({plan}). Use another checkpoint folder or delete it")
        k = int(d["k"])
        for i, obs in enumerate(observers):
            prefix = f"obs{i}__"
            obs.load_state_dict({key[len(prefix):]: d[key] for key in d.files if key.startswith(prefix)})
        rows = []
        if "ledger_keys" in d.files:
            keys = [str(s) for s in d["ledger_keys"]]
            rows = [dict(zip(keys, row)) for row in d["ledger_rows"]]
    sim = sim_type.load(sub / "engine.npz")
    return sim, k, rows


def run(sim, t_end, *, sample_interval, first_sample=None, observers=(), checkpoint=None,
        checkpoint_every=120.0, progress=True, wall_limit=None, description="run",
        fingerprint="") -> Run:
    """Drive ``sim`` to ``t_end`` [s], sampling every ``sample_interval`` [s].

    Ctrl-C (SIGINT) stops the run at the end of the current sample with
    ``RunStatus.INTERRUPTED``, a checkpoint written when a folder was given.

    Parameters
    ----------
    sim : a stepping Simulation (softdem or ed_bed)
    t_end : float
        Simulated time to reach [s].
    sample_interval : float
        Time between samples [s]; samples at ``first_sample + k sample_interval``.
    first_sample : float, optional
        Time of the first sample [s] (default: ``sim.t``, i.e. sample at once).
    observers : sequence
        Objects with ``observe(sample)``, ``state_dict()`` and ``load_state_dict(d)``.
    checkpoint : path, optional
        Checkpoint folder. When it holds a complete checkpoint the run resumes from it.
    checkpoint_every : float
        Wall seconds between checkpoints (one is also written at the end and on Ctrl-C).
    wall_limit : float, optional
        Wall-time bound [s]; the run stops with ``RunStatus.WALL_LIMIT`` when it is hit.
    fingerprint : str
        Identifies the configuration (e.g. a case key); a checkpoint written by a run with
        another fingerprint, engine, sampling plan or t_end is refused with ValueError.
    """
    if not sample_interval > 0:
        raise ValueError(f"sample_interval: must be > 0 s, got {sample_interval}")
    if not t_end >= sim.t:
        raise ValueError(f"t_end: must be >= the simulation's time {sim.t} s, got {t_end}")
    if wall_limit is not None and not wall_limit > 0:
        raise ValueError(f"wall_limit: must be > 0 s, got {wall_limit}")
    observers = tuple(observers)
    first = float(sim.t if first_sample is None else first_sample)
    t_start = float(sim.t)
    k, rows = 0, []
    folder = Path(checkpoint) if checkpoint is not None else None
    plan = (f"{type(sim).__module__}.{type(sim).__name__} first={first!r} "
            f"interval={float(sample_interval)!r} t_end={float(t_end)!r} "
            f"observers={[type(o).__name__ for o in observers]} {fingerprint}")
    if folder is not None and (folder / "current").exists():
        sim, k, rows = _load_checkpoint(folder, type(sim), observers, plan)
    n_total = _sample_count(first, sample_interval, t_end)
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=n_total, initial=k, desc=description, unit="sample", leave=False,
                   disable=None)
    wall0 = time.perf_counter()
    last_ckpt = wall0
    status, message = RunStatus.FINISHED, "reached t_end"
    # Ctrl-C is deferred to the end of the current sample, so that the observers, the ledger
    # series and the sample counter always agree in what a checkpoint keeps
    stop = []
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    try:
        while k < n_total:
            if stop:
                raise KeyboardInterrupt
            tk = first + k * sample_interval
            if tk > sim.t:
                sim.advance_to(tk)
            sample = sim.sample()
            for obs in observers:
                obs.observe(sample)
            row = {"t": float(sample.t)}
            row.update({key: float(val) for key, val in sim.ledger.to_dict().items()})
            rows.append(row)
            k += 1
            if bar is not None:
                bar.update(1)
            now = time.perf_counter()
            if folder is not None and now - last_ckpt >= checkpoint_every:
                _save_checkpoint(folder, sim, observers, k, rows, plan)
                last_ckpt = now
            if wall_limit is not None and now - wall0 > wall_limit:
                status = RunStatus.WALL_LIMIT
                message = (f"wall-time bound {wall_limit:g} s hit at t = {sim.t:.6g} s "
                           f"({k} of {n_total} samples)")
                break
        if status == RunStatus.FINISHED and t_end > sim.t:
            sim.advance_to(t_end)
    except KeyboardInterrupt:
        status = RunStatus.INTERRUPTED
        message = f"interrupted at t = {sim.t:.6g} s after {k} of {n_total} samples; measurements kept"
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
        if bar is not None:
            bar.close()
    if folder is not None:
        _save_checkpoint(folder, sim, observers, k, rows, plan)
    ledger = pd.DataFrame(rows)
    return Run(status=status, message=message, simulation=sim, observers=observers,
               ledger=ledger, samples=k, t_start=t_start, t_end=float(sim.t),
               wall_seconds=time.perf_counter() - wall0)

"""LIGGGHTS 3.8 running the paper bed's deck (``studies/data/liggghts``).

``settle_liggghts`` pours and settles the bed (``in.settle``, its ``insert/pack`` seed
chosen: one packing per seed) in ``settled-<key>``; ``run_liggghts`` vibrates a settled bed
(``in.vibrate``: a transient, then a recording window with a per-particle dump every
``dump_every`` steps) in ``liggghts-<key>``. Each works in a temporary folder renamed to its
``<key>`` (SHA-256 of the configuration) only when the run finished and ``run.json`` is
written, so a half-finished run is never read and a finished one is reused. Without the binary
it raises ``LiggghtsMissing`` naming the package (``apt-get install -y liggghts``).
``LiggghtsWindow`` times windows of the settled bed for the benches.
"""
from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import os
import re
import shutil
import subprocess
import time
import uuid
from pathlib import Path

import numpy as np

from ..lab.storage import write_json
from .dump import DECK_DENSITY, DECK_RADIUS, read_dump

__all__ = ["PEER_DECK", "DECK_RADIUS", "DECK_DENSITY", "DECK_SEED", "PACKING_SEEDS",
           "LiggghtsMissing", "LiggghtsRun", "LiggghtsSettled", "LiggghtsWindow",
           "liggghts_executable", "copy_deck", "deck_config", "set_insertion_seed",
           "settle_command", "vibrate_command", "run_logged", "recording_steps",
           "settle_liggghts", "run_liggghts", "liggghts_settled_state"]

#: the LIGGGHTS deck of the paper bed (README.md there), shipped so that a checkout anywhere
#: finds it
PEER_DECK = Path(__file__).resolve().parents[1] / "data" / "liggghts"
class LiggghtsMissing(RuntimeError):
    """The ``liggghts`` binary is not on PATH."""


def liggghts_executable() -> str:
    """Path of the ``liggghts`` binary; raises ``LiggghtsMissing`` naming what to install."""
    exe = shutil.which("liggghts")
    if exe is None:
        raise LiggghtsMissing("liggghts not installed: the LIGGGHTS 3.8 binary 'liggghts' is not "
                              "on PATH (Debian/Ubuntu: apt-get install -y liggghts)")
    return exe


def copy_deck(dest, deck=None) -> Path:
    """Copy the deck folder to ``dest`` (LIGGGHTS writes ``log.liggghts`` where it runs)."""
    src = Path(PEER_DECK if deck is None else deck).resolve()
    if not (src / "in.vibrate").is_file():
        raise FileNotFoundError(f"LIGGGHTS deck not found at {src} (in.settle, in.vibrate, "
                                "common.in, floor.stl)")
    shutil.copytree(src, dest, copy_function=shutil.copyfile)   # writable, whatever the source
    os.chmod(dest, 0o755)
    return Path(dest)


def settle_command(exe, dt, restart, tsettle) -> list:
    """``in.settle``: pour the 1440 spheres and let them settle for ``tsettle`` [s]."""
    return [exe, "-in", "in.settle", "-var", "dt", repr(float(dt)), "-var", "restart", restart,
            "-var", "tsettle", repr(float(tsettle))]


def vibrate_command(exe, dt, amplitude, frequency, restart, transient, duration, *,
                    dump_every=0, dump_file="none", thermo_every=10000, floor_restitution=1.0,
                    ranks=1) -> list:
    """``in.vibrate``: ``transient`` [s] without dumps, then ``duration`` [s] with a dump every
    ``dump_every`` steps (0: none); on ``ranks`` > 1 MPI ranks split along x."""
    cmd = [exe, "-in", "in.vibrate", "-var", "dt", repr(float(dt)), "-var", "A",
           repr(float(amplitude)), "-var", "f", repr(float(frequency)), "-var", "restart", restart,
           "-var", "tequil", repr(float(transient)), "-var", "trec", repr(float(duration)),
           "-var", "thermoevery", str(int(thermo_every)), "-var", "ew", repr(float(floor_restitution)),
           "-var", "dumpevery", str(int(dump_every)), "-var", "dumpfile", str(dump_file)]
    if ranks > 1:
        cmd = ["mpirun", "--allow-run-as-root", "-np", str(ranks)] + cmd + ["-var", "px", str(ranks)]
    return cmd


def run_logged(cmd, cwd, log) -> str:
    """Run ``cmd`` in ``cwd`` with stdout and stderr in ``cwd/log`` (``-screen none`` crashes
    this build); returns the log; a failure raises RuntimeError with the log's tail."""
    path = Path(cwd) / log
    with open(path, "w") as fh:
        rc = subprocess.run(cmd, cwd=cwd, stdout=fh, stderr=subprocess.STDOUT).returncode
    text = path.read_text(errors="replace")
    if rc != 0:
        tail = "\n".join(text.splitlines()[-15:])
        raise RuntimeError(f"{' '.join(map(str, cmd[:3]))} ... failed with exit status {rc} in "
                           f"{cwd}; end of {log}:\n{tail}")
    return text


def _c_round(x) -> int:
    """C's round(), half away from zero, as LIGGGHTS's ``round()`` (x >= 0)."""
    return int(math.floor(x + 0.5))


def recording_steps(dt, transient, duration, dump_every) -> np.ndarray:
    """Time steps of the recording window's dumps: the multiples of ``dump_every`` in
    (n_eq, n_eq + n_rec], n = round(seconds / dt) as ``in.vibrate`` counts them."""
    neq, nrec, k = _c_round(transient / dt), _c_round(duration / dt), int(dump_every)
    first = (neq // k + 1) * k
    return np.arange(first, neq + nrec + 1, k, dtype=np.int64)


@dataclasses.dataclass(frozen=True)
class _LiggghtsFolder:
    """A complete LIGGGHTS run folder: its path, the configuration and the run's facts
    (``run.json``, written by ``_publish``)."""
    folder: Path
    config: dict
    info: dict


class LiggghtsRun(_LiggghtsFolder):
    """A finished LIGGGHTS run: its folder, the dump, the configuration and run facts."""

    @property
    def dump(self) -> Path:
        return self.folder / "bed.dump"

    @property
    def steps(self) -> np.ndarray:
        c = self.config
        return recording_steps(c["dt"], c["transient"], c["duration"], c["dump_every"])

    def samples(self):
        """The recording window's frames as ``softdem.Sample`` objects (a generator)."""
        c = self.config
        return read_dump(self.dump, dt=c["dt"], amplitude=c["amplitude"],
                         frequency=c["frequency"], steps=self.steps)


def liggghts_settled_state(lig):
    """The settled bed of a finished run or settling (``LiggghtsRun``, ``LiggghtsSettled``:
    its ``settled.restart``) as (x, v, w) arrays in id order.

    Runs ``in.vibrate`` for one step with A = 0 from the restart, dumping every step, in the
    run's folder (``settled.dump``, written under a temporary name and renamed), and parses
    its step-0 frame: the restart's positions, velocities and spins. The contact history
    (LIGGGHTS's shear displacements) is not in the dump.
    """
    dump = lig.folder / "settled.dump"
    if not dump.is_file():
        exe = liggghts_executable()
        tmp = f".settled-{uuid.uuid4().hex[:8]}.dump"
        c = lig.config
        try:
            run_logged(vibrate_command(exe, c["dt"], 0.0, c.get("frequency", 100.0),
                                       "settled.restart", 0.0, c["dt"], dump_every=1,
                                       dump_file=tmp,
                                       floor_restitution=c.get("floor_restitution", 1.0)),
                       lig.folder, "settled.out")
            os.replace(lig.folder / tmp, dump)
        finally:
            (lig.folder / tmp).unlink(missing_ok=True)
    (s,) = read_dump(dump, dt=lig.config["dt"], amplitude=0.0, frequency=0.0, steps=[0])
    return np.array(s.x), np.array(s.v), np.array(s.w)


def _last_thermo(log, column):
    """Last value of a thermo ``column`` (header name, e.g. ``KinEng``, ``zcm``) in a LIGGGHTS
    log; None when absent. Only all-numeric rows under a ``Step`` header count."""
    head, val = None, None
    for line in log.splitlines():
        words = line.split()
        if words and words[0] == "Step":
            head = words
            continue
        if head and len(words) == len(head) and column in head:
            try:
                row = [float(w) for w in words]
            except ValueError:
                continue
            val = row[head.index(column)]
    return val


def deck_config(deck=None) -> dict:
    """SHA-256 prefixes of the deck's input files (part of every run's cache key)."""
    deck = Path(PEER_DECK if deck is None else deck).resolve()
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()[:16]
            for p in sorted(deck.glob("*")) if p.suffix in (".in", ".stl") or p.name.startswith("in.")}


def _key(config) -> str:
    return hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()[:16]


def set_insertion_seed(folder, seed) -> None:
    """Rewrite ``in.settle`` in a copied deck so that ``fix insert/pack`` draws the pour with
    ``seed`` (a prime > 10000, as LIGGGHTS's random generators ask): another packing of the
    same 1440 spheres. ValueError when the deck has no ``insert/pack seed`` to replace."""
    path = Path(folder) / "in.settle"
    text = path.read_text()
    new, n = _SEED.subn(lambda m: f"{m.group(1)}{int(seed)}", text)
    if n != 1:
        raise ValueError(f"{path}: expected one 'insert/pack seed <n>', found {n}")
    path.write_text(new)


_SEED = re.compile(r"(insert/pack\s+seed\s+)(\d+)")


def _check_seed(seed):
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not seed > 10000 \
            or not _is_prime(int(seed)):
        raise ValueError(f"seed: LIGGGHTS's insertion seed must be a prime > 10000, got {seed!r}")


def _is_prime(n) -> bool:
    if n < 2 or n % 2 == 0:
        return n == 2
    k = 3
    while k * k <= n:
        if n % k == 0:
            return False
        k += 2
    return True


#: the deck's own insertion seed (``in.settle``); ``PACKING_SEEDS`` are further primes for
#: other packings (the 3, 4, 5, 6 and 7 millionth primes)
DECK_SEED = 49979687
PACKING_SEEDS = (49979687, 67867967, 86028121, 104395301, 122949823)


class LiggghtsSettled(_LiggghtsFolder):
    """A settled bed of the deck: ``settled.restart`` in ``folder``, poured with ``seed``."""

    @property
    def restart(self) -> Path:
        return self.folder / "settled.restart"

    def state(self):
        """The settled bed as (x, v, w) arrays in id order (``liggghts_settled_state``)."""
        return liggghts_settled_state(self)


def _finished(final: Path):
    """The ``run.json`` of a complete run folder ``final``, or None."""
    if (final / "run.json").is_file():
        return json.loads((final / "run.json").read_text())
    return None


@contextlib.contextmanager
def _building(work: Path, final: Path):
    """A temporary folder beside ``final`` for a run in progress, removed if the run fails
    (so that a folder named ``final`` is always complete)."""
    work.mkdir(parents=True, exist_ok=True)
    tmp = work / f".tmp-{final.name}-{uuid.uuid4().hex[:8]}"
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _publish(tmp: Path, final: Path, config: dict, info: dict) -> None:
    """Write the run's ``run.json`` and rename its folder ``tmp`` to ``final``."""
    write_json(tmp / "run.json", {"config": config, "info": info})
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)


def settle_liggghts(seed=DECK_SEED, *, dt=1e-5, tsettle=1.5, work="studies_out/peers",
                    reuse=True, deck=None) -> LiggghtsSettled:
    """Pour and settle the deck's bed (``in.settle``) with insertion seed ``seed`` for
    ``tsettle`` [s] at ``dt`` [s]; cached in ``work/settled-<key>`` (written under a temporary
    name, renamed when complete; reused when ``reuse``)."""
    for name, val in (("dt", dt), ("tsettle", tsettle)):
        if not val > 0:
            raise ValueError(f"{name}: must be > 0, got {val}")
    _check_seed(seed)
    exe = liggghts_executable()
    config = {"code": "liggghts-settle", "seed": int(seed), "dt": float(dt),
              "tsettle": float(tsettle), "deck": deck_config(deck)}
    work = Path(work)
    final = work / f"settled-{_key(config)}"
    done = _finished(final) if reuse else None
    if done is not None:
        return LiggghtsSettled(final, done["config"], done["info"])
    with _building(work, final) as tmp:
        copy_deck(tmp, deck)
        set_insertion_seed(tmp, seed)
        w0 = time.perf_counter()
        log = run_logged(settle_command(exe, dt, "settled.restart", tsettle), tmp, "settle.out")
        info = {"wall_settle": time.perf_counter() - w0, "settled_ke": _last_thermo(log, "KinEng"),
                "settled_zcm": _last_thermo(log, "zcm"), "atoms": _last_thermo(log, "Atoms"),
                "liggghts": exe}
        _publish(tmp, final, config, info)
    return LiggghtsSettled(final, config, info)


def run_liggghts(amplitude=0.001, frequency=100.0, *, dt=1e-5, transient=0.5, duration=1.0,
                 dump_every=97, tsettle=1.5, floor_restitution=1.0, work="studies_out/peers",
                 reuse=True, deck=None, seed=DECK_SEED) -> LiggghtsRun:
    """Vibrate the deck's bed settled with insertion ``seed`` (``settle_liggghts``, ``tsettle``
    [s]) at A [m], f [Hz]; dumps every ``dump_every`` steps.

    ``transient`` [s] runs without dumps, ``duration`` [s] is the recording window. The
    result lives in ``work/liggghts-<key>`` (key: SHA-256 of the configuration), written
    under a temporary name and renamed when complete; with ``reuse`` a complete folder of the
    same configuration is returned without running. Raises ``LiggghtsMissing`` without the
    binary and RuntimeError (with the log's tail) when a run fails.
    """
    for name, val in (("dt", dt), ("duration", duration), ("tsettle", tsettle)):
        if not val > 0:
            raise ValueError(f"{name}: must be > 0, got {val}")
    if not transient >= 0:
        raise ValueError(f"transient: must be >= 0 s, got {transient}")
    if int(dump_every) < 1:
        raise ValueError(f"dump_every: must be >= 1 step, got {dump_every}")
    _check_seed(seed)
    if len(recording_steps(dt, transient, duration, dump_every)) < 2:
        raise ValueError(f"duration: {duration} s holds fewer than two dumps every {dump_every} steps")
    exe = liggghts_executable()
    config = {"code": "liggghts", "amplitude": float(amplitude), "frequency": float(frequency),
              "dt": float(dt), "transient": float(transient), "duration": float(duration),
              "dump_every": int(dump_every), "tsettle": float(tsettle),
              "floor_restitution": float(floor_restitution), "seed": int(seed),
              "deck": deck_config(deck)}
    work = Path(work)
    final = work / f"liggghts-{_key(config)}"
    done = _finished(final) if reuse else None
    if done is not None:
        return LiggghtsRun(final, done["config"], done["info"])
    settled = settle_liggghts(seed, dt=dt, tsettle=tsettle, work=work, reuse=reuse, deck=deck)
    with _building(work, final) as tmp:
        copy_deck(tmp, deck)
        shutil.copyfile(settled.restart, tmp / "settled.restart")
        shutil.copyfile(settled.folder / "settle.out", tmp / "settle.out")
        w1 = time.perf_counter()
        vlog = run_logged(vibrate_command(exe, dt, amplitude, frequency, "settled.restart",
                                          transient, duration, dump_every=dump_every,
                                          dump_file="bed.dump", thermo_every=10000,
                                          floor_restitution=floor_restitution), tmp, "vibrate.out")
        w2 = time.perf_counter()
        if not (tmp / "bed.dump").is_file():
            raise RuntimeError(f"LIGGGHTS finished without writing {tmp / 'bed.dump'}")
        info = {"wall_settle": settled.info["wall_settle"], "wall_vibrate": w2 - w1,
                "settled_ke": settled.info["settled_ke"], "settled_zcm": settled.info["settled_zcm"],
                "atoms_end": _last_thermo(vlog, "Atoms"), "liggghts": exe,
                "settled": str(settled.folder)}
        _publish(tmp, final, config, info)
    return LiggghtsRun(final, config, info)


class LiggghtsWindow:
    """The deck settled once in ``workdir``; ``window(duration)`` vibrates the settled bed at
    1 mm / 100 Hz for ``duration`` [s] at dt = 1e-5 s and returns LIGGGHTS's own loop rate
    (particle-steps/s, its start-up excluded). ``error`` says why it cannot run (then None)."""

    def __init__(self, workdir, tsettle=1.0):
        self.error = None
        try:
            self.exe = liggghts_executable()
            self.dir = copy_deck(os.path.join(workdir, "liggghts"))
        except (LiggghtsMissing, FileNotFoundError) as exc:
            self.error = str(exc)
            return
        self.restart = "settled.restart"
        run_logged(settle_command(self.exe, 1e-5, self.restart, tsettle), self.dir, "settle.out")
        self.runs = 0

    def window(self, duration, ranks=1):
        self.runs += 1
        out = run_logged(vibrate_command(self.exe, 1e-5, 0.001, 100.0, self.restart, duration, 0,
                                         thermo_every=10000, ranks=ranks), self.dir,
                         f"vibrate{ranks}-{self.runs}.out")
        m = re.findall(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms",
                       out)
        if not m:
            raise RuntimeError(f"could not read LIGGGHTS's loop time in {self.dir}")
        w, _, steps, n = m[0]
        return int(n) * int(steps) / float(w)

"""The stepping object: ``Simulation(scene, state, options)``.

The stepping protocol shared with the soft-sphere engine: ``advance_to(t)`` processes every
event up to t [s]; ``sample()`` returns a read-only ``Sample``; ``ledger`` the energy
``Ledger``; ``save(path)`` / ``Simulation.load(path)`` a checkpoint continued bit-identically;
after a ``SimulationError`` the object refuses to step (``failure``). Beyond it:
``advance_collisions(n)``, ``virial_pressure(since)``, ``state()``, ``trace()``.

This layer validates, packs plain arrays (``_packing``), calls the compiled loop (``loop``)
and turns its status into a named exception. Sampling and the ledger read the delayed states
on the side: nothing they do changes the trajectory.
"""
from __future__ import annotations

import math
import os
from typing import Optional

import numpy as np

from . import checkpoint
from . import engine as E
from ._geometry import worst_overlap
from ._jit import announce_compile
from ._packing import ARRAYS, loop_arrays, pack, sync
from .config import Options, Scene, State, check_state
from .errors import (CheckpointError, EventStorm, FailedSimulationError, NonFiniteError,
                     OverlapError, SimulationError)
from .ledger import Ledger
from .loop import init_calendar, run_events
from .pressure import VirialPressure, virial_pressure
from .sample import Sample, read_only_copy

__all__ = ["Simulation"]


class Simulation:
    """Event-driven inelastic (rough) hard spheres on a vibrating floor: a stepping object.

    ``Simulation(scene, state, options=None)`` checks ``state`` against ``scene`` (ValueError
    naming the field). ``advance_to(t)`` processes every event up to t [s] and returns 0, or
    raises a ``SimulationError`` (``EventStorm``, ``OverlapError``, ``NonFiniteError``), kept
    in ``failure``; ``advance_collisions(n)``; ``sample()``, ``ledger``, ``state()``,
    ``virial_pressure(since)``, ``trace()``, ``save(path)``, ``Simulation.load(path)``.
    """

    def __init__(self, scene: Scene, state: State, options: Optional[Options] = None):
        if not isinstance(scene, Scene):
            raise ValueError(f"scene = {scene!r} is invalid; allowed: an ed_bed.Scene")
        if options is None:
            options = Options()
        if not isinstance(options, Options):
            raise ValueError(f"options = {options!r} is invalid; allowed: an ed_bed.Options")
        announce_compile((run_events, init_calendar, sync, worst_overlap))
        check_state(scene, state)
        self.scene = scene
        self.options = options
        self.failure = None
        self._a = pack(scene, state, options)
        self._init_held()
        a = self._a
        init_calendar(state.t, loop_arrays(a))

    def _energies(self):
        x, v = self._synced()
        a = self._a
        m = a["M"]
        ekt = 0.5 * float(np.sum(m * np.sum(v * v, axis=1)))
        ekr = 0.5 * float(np.sum(a["INER"] * np.sum(a["W"] * a["W"], axis=1)))
        pot = float(np.sum(m * a["fp"][E.F_G] * x[:, 2]))
        return ekt, ekr, pot

    def _init_held(self):
        self._held_initial = float(sum(self._energies()))

    def _synced(self):
        a = self._a
        n = a["X"].shape[0]
        xo = np.empty((n, 3))
        vo = np.empty((n, 3))
        sync(self.t, a["X"], a["V"], a["TP"], a["RIDE"], a["R"], a["fp"], xo, vo)
        return xo, vo

    # ------------------------------------------------------------------ protocol
    @property
    def t(self) -> float:
        """Current simulated time [s]."""
        return float(self._a["clock"][0])

    def advance_to(self, t: float) -> int:
        """Process every event with time <= t [s]; afterwards ``self.t == t``. Returns 0.

        Raises a ``SimulationError`` (``EventStorm``, ``OverlapError``, ``NonFiniteError``) on a
        numerical failure; ``self.failure`` is then that exception, and every later call raises
        ``FailedSimulationError`` (the state is not one to step on from)."""
        self._refuse_if_failed()
        t = float(t)
        if not math.isfinite(t) or t < self.t:
            raise ValueError(f"t = {t!r} is invalid; allowed: a finite time >= the current {self.t!r} s")
        return self._run(t)

    def advance_collisions(self, n: int, t_max: float = math.inf) -> int:
        """Process events until ``n`` more sphere-sphere collisions have been executed (as
        DynamO's ``dynarun -c``), or until ``t_max`` [s] comes first. Afterwards ``self.t`` is
        the time of the n-th collision (``t_max`` if that came first; the last event's time if
        no event is left). Returns the number of collisions executed.

        The run stops between two events, so ``advance_collisions`` then ``advance_to`` gives
        the same trajectory, bit for bit, as ``advance_to`` alone. It runs in slices of 10^6
        events, between which Ctrl-C is honoured (a gas whose spheres never meet would
        otherwise never return). Failures as in ``advance_to``."""
        self._refuse_if_failed()
        if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"n = {n!r} is invalid; allowed: an integer >= 0 (collisions)")
        t_max = float(t_max)
        if math.isnan(t_max) or t_max < self.t:
            raise ValueError(f"t_max = {t_max!r} is invalid; allowed: a time >= the current "
                             f"{self.t!r} s, or inf")
        a = self._a
        c = a["CNTR"]
        ip = a["ip"]
        start = int(c[E.C_PP])
        target = start + int(n)
        ip[E.I_STOP_PP] = target
        try:
            while c[E.C_PP] < target:
                ip[E.I_STOP_EV] = int(c[E.C_EVENTS]) + 1_000_000
                self._run(t_max)
                if self.t >= t_max or not a["TT"][1] < math.inf:
                    break
        finally:
            ip[E.I_STOP_PP] = E.NEVER
            ip[E.I_STOP_EV] = E.NEVER
        return int(c[E.C_PP]) - start

    def virial_pressure(self, since: Ledger) -> "VirialPressure":
        """Pressure and compressibility factor of a bulk gas from the collision virial between
        the ledger ``since`` (read earlier from this simulation) and now
        (``ed_bed.virial_pressure``)."""
        return virial_pressure(since, self.ledger, self.scene)

    def _refuse_if_failed(self):
        f = self.failure
        if f is not None:
            raise FailedSimulationError(
                f"this simulation failed at t = {f.t!r} s with {type(f).__name__} and cannot step "
                f"on: {f.message}", t=f.t, particles=f.particles,
                advice="build a new Simulation from a checkpoint saved before the failure, "
                       f"after the change advised: {f.advice}") from f

    def _run(self, t):
        a = self._a
        st = run_events(t, loop_arrays(a))
        if st != E.Status.OK:
            self.failure = self._failure(int(st))
            raise self.failure
        return int(st)

    def _failure(self, st) -> SimulationError:
        d = self._a["diag"]
        fp = self._a["fp"]
        if st == E.Status.STORM:
            return EventStorm(
                f"event storm at t = {d[0]:.9g} s: {d[3]:.3g} events per sphere per simulated "
                f"second over the last {int(self._a['CNTR'][E.C_WIN])} events, above "
                f"Options.storm_bound = {fp[E.F_STORM]:.3g}; {int(d[2])} of {self.scene.n} spheres "
                f"involved, at heights z = {d[4]:.4g} .. {d[5]:.4g} m (mean {d[1]:.4g} m); busiest "
                f"sphere {int(d[6])} ({int(d[7])} events in the window). Likely inelastic collapse "
                f"or resting contacts", t=d[0], particles=(int(d[6]),),
                advice=f"enable or lengthen the TC rule (Options.tc, now {fp[E.F_TC]:.3g} s), raise "
                       f"Options.sticking_threshold (now {fp[E.F_VSTICK]:.3g} m/s) so spheres ride "
                       "the floor, or raise Options.storm_bound if the rate is physical")
        if st == E.Status.OVERLAP:
            return OverlapError(
                f"spheres {int(d[1])} and {int(d[2])} overlap by {d[3]:.3g} of their contact "
                f"distance at t = {d[0]:.9g} s (Options.overlap_tolerance = {fp[E.F_OVTOL]:.3g})",
                t=d[0], particles=(int(d[1]), int(d[2])),
                advice="hard spheres never overlap beyond round-off: raise "
                       "Options.overlap_tolerance if this is round-off, else report the scene "
                       "(save a checkpoint before the failure)")
        return NonFiniteError(
            f"sphere {int(d[1])} got a non-finite velocity at t = {d[0]:.9g} s", t=d[0],
            particles=(int(d[1]),),
            advice="check the Scene for extreme values (restitution law, Floor) and keep the "
                   "TC rule on (Options.tc)")

    def sample(self) -> Sample:
        """Read-only snapshot at ``self.t``; computed on the side, writes nothing."""
        a = self._a
        x, v = self._synced()
        b = self.scene.box
        for k, (length, per) in enumerate(zip(b.lengths, b.periodic)):
            if per:
                x[:, k] = np.mod(x[:, k], length)
                x[x[:, k] >= length, k] = 0.0
        fl = self.scene.floor
        t = self.t
        if fl is not None:
            phase = (fl.frequency * t + fl.phase / (2.0 * math.pi)) % 1.0
            fz, fv = fl.position(t), fl.velocity(t)
        else:
            phase = fz = fv = 0.0
        nb = int(a["ip"][E.I_NBINS])
        ns = int(a["SH"].shape[1])
        return Sample(t=t, phase=float(phase), floor_z=float(fz), floor_v=float(fv), x=read_only_copy(x), v=read_only_copy(v),
                      w=read_only_copy(a["W"]), m=read_only_copy(a["M"]), r=read_only_copy(a["R"]), box=b.lengths,
                      dissipation=read_only_copy(a["DH"][:nb]) if nb else None,
                      dissipation_edges=read_only_copy(a["DE"]) if nb else None,
                      stress=read_only_copy(a["SH"]) if ns else None,
                      stress_edges=read_only_copy(a["SE"]) if ns else None,
                      riding=read_only_copy(a["RIDE"] != 0))

    @property
    def ledger(self) -> Ledger:
        a = self._a
        led = a["LED"]
        c = a["CNTR"]
        x, v = self._synced()
        ekt, ekr, pot = self._energies()
        # floor work done on riding spheres since their last update
        rid = np.flatnonzero(a["RIDE"])
        g = a["fp"][E.F_G]
        m = a["M"]
        fw = float(led[E.L_FLOOR]) + float(np.sum(
            m[rid] * (0.5 * (v[rid, 2] ** 2 - a["V"][rid, 2] ** 2) + g * (x[rid, 2] - a["X"][rid, 2]))))
        diss = float(led[E.L_PPN] + led[E.L_PPT] + led[E.L_PFN] + led[E.L_PFT])
        held = ekt + ekr + pot
        return Ledger(
            floor_work=fw, lid_work=float(led[E.L_LID]),
            dissipated_pp_normal=float(led[E.L_PPN]), dissipated_pp_tangential=float(led[E.L_PPT]),
            dissipated_pf_normal=float(led[E.L_PFN]), dissipated_pf_tangential=float(led[E.L_PFT]),
            kinetic_translational=ekt, kinetic_rotational=ekr, potential=pot, elastic=0.0,
            held=held, held_initial=self._held_initial, dissipated=diss,
            residual=fw + float(led[E.L_LID]) - diss - (held - self._held_initial),
            events=int(c[E.C_EVENTS]), collisions=int(c[E.C_PP]), floor_collisions=int(c[E.C_FLOOR]),
            lid_collisions=int(c[E.C_LID]), cell_crossings=int(c[E.C_CELL]),
            takeoffs=int(c[E.C_TAKEOFF]), riding_entries=int(c[E.C_RIDE]), stale=int(c[E.C_STALE]),
            rechecks=int(c[E.C_RECHECK]), tc_elastic=int(c[E.C_TC]),
            collision_virial=float(led[E.L_VIR]), advancement_steps=int(c[E.C_ADVANCE]),
            t=self.t)

    def state(self) -> State:
        """The engine's state at ``self.t`` (positions wrapped, z from the floor's mean),
        checked against the scene like any State."""
        s = self.sample()
        state = State(x=s.x, v=s.v, w=s.w, t=s.t, riding=s.riding)
        check_state(self.scene, state)
        return state

    @property
    def tc(self) -> float:
        """The TC time in use [s]."""
        return float(self._a["fp"][E.F_TC])

    def trace(self) -> dict:
        """The event trace (Options.trace > 0): arrays ``t`` [s], ``kind`` (EventKind), ``i``,
        ``j`` (-1 for walls), ``z`` [m] and ``v`` (n, 3) [m/s] of sphere i just after the event,
        ``riding`` (i rides the floor afterwards); ``lost``: events that did not fit."""
        a = self._a
        k = int(a["CNTR"][E.C_TRACE])
        f = a["TRF"][:k]
        g = a["TRI"][:k]
        return dict(t=f[:, 0].copy(), z=f[:, 1].copy(), v=f[:, 2:5].copy(), kind=g[:, 0].copy(),
                    i=g[:, 1].copy(), j=g[:, 2].copy(), riding=g[:, 3].astype(bool),
                    lost=int(a["CNTR"][E.C_TRACE_LOST]))

    # ------------------------------------------------------------------ persistence
    def save(self, path) -> None:
        """Write the full state (calendar included) to ``path`` (.npz), atomically and
        durably (``checkpoint.write``)."""
        meta = {"scene": checkpoint.scene_to_dict(self.scene), "options": checkpoint.options_to_dict(self.options),
                "held_initial": self._held_initial}
        checkpoint.write(path, meta, self._a)

    @classmethod
    def load(cls, path) -> "Simulation":
        """Rebuild a simulation saved by ``save``; the continued run is bit-identical.
        ``CheckpointError`` if ``path`` is not a valid ed_bed checkpoint."""
        path = os.fspath(path)
        meta, arrays = checkpoint.read(path)
        try:
            scene = checkpoint.scene_from_dict(meta["scene"])
            options = checkpoint.options_from_dict(meta["options"])
            held = float(meta["held_initial"])
        except (KeyError, TypeError, ValueError, AttributeError) as e:
            raise CheckpointError(path, f"its scene or options are invalid ({e})") from e
        if not math.isfinite(held):
            raise CheckpointError(path, f"held_initial = {held!r} is not finite")
        n = scene.n
        zero = np.zeros((n, 3))
        template = pack(scene, State(x=zero, v=zero, w=zero), options)
        if "TT" not in arrays and "TREE" in arrays and arrays["TREE"].shape == template["TREE"].shape:
            arrays["TT"] = np.full(arrays["TREE"].size, np.inf)  # format 1: rebuilt below
        if "CNTR" in arrays and arrays["CNTR"].dtype == np.int64 and arrays["CNTR"].ndim == 1 \
                and arrays["CNTR"].size < E.NC:  # format 1 had fewer counters: start them at 0
            arrays["CNTR"] = np.concatenate([arrays["CNTR"],
                                             np.zeros(E.NC - arrays["CNTR"].size, np.int64)])
        ip = arrays.get("ip")
        if ip is not None and ip.dtype == np.int64 and ip.ndim == 1 and ip.size == E.I_STOP_PP:
            arrays["ip"] = np.concatenate([ip, [E.NEVER, E.NEVER]])  # format 1: no stop targets
        if options.stress_edges is None:  # formats 1, 2 had no stress arrays: it was off
            for k in ("SH", "SE"):
                arrays.setdefault(k, template[k])
        template = {k: template[k] for k in ARRAYS}
        checkpoint.check_arrays(
            path, arrays, template, exact=("R", "M", "INER", "fp", "ip", "GF", "GI", "DE", "SE"),
            finite=("X", "V", "W", "TP", "LED", "DH", "SH", "clock"), no_nan=("TL", "EVT", "PT"))
        a = {k: np.ascontiguousarray(arrays[k]) for k in ARRAYS}
        checkpoint.check_engine_arrays(path, a, n)
        self = cls.__new__(cls)
        self.scene = scene
        self.options = options
        self.failure = None
        self._a = a
        self._held_initial = held
        x, v = self._synced()
        try:
            check_state(scene, State(x=x, v=v, w=a["W"], t=self.t, riding=a["RIDE"] != 0))
        except ValueError as e:
            raise CheckpointError(path, f"its state is invalid ({e})") from e
        return self

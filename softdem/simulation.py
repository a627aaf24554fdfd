"""The softdem stepping object (the stepping protocol of the README).

``Simulation(scene, state, options)`` validates, packs the scene into plain arrays, builds
the neighbour list, evaluates the initial forces and then advances with the compiled loop
of ``softdem._kernel``.  Internally particles are kept in cell order (``ids`` maps back);
everything the public layer returns is in the order of the State it was built from.
"""
from __future__ import annotations

import json
import os
import math
import time
import warnings

import numba
import numpy as np

from . import _kernel as K
from ._energy import energies as _energies_kernel
from .contact import ContactRules, damping_time_step, hertz_contact_time, hertz_max_overlap, pair_constants
from .errors import (CheckpointError, EnergyGrowthError, FailedSimulationError,
                     InitialOverlapError, NeighbourOverflowError, NonFiniteError, OverlapError,
                     ParallelStallError, SimulationError)
from .ledger import Ledger, Sample
from .neighbours import NH, NPA, NPC, NPH, grid_shape, rebuild
from .options import Options
from .scene import Scene
from .state import State
from ._storage import atomic_savez, checked, read_npz
from ._barrier import pauses
from ._jit import njit, prefer_openmp

__all__ = ["Simulation"]

_FORMAT = 2
# format 1 (before the ledger's stick-slip booking) held the ledger term G where format 2
# holds each contact's 'stuck at the previous step' flag (hist[:, 4], ph[:, 8:10])
# arrays that make up the full dynamic state (saved and restored verbatim)
_DYN = ("pa", "pc", "ph", "ids", "xref", "start", "nbr", "hist", "esrr", "esmm",
        "bounds", "pbounds", "fb", "acc", "dh", "dmax", "counters", "led", "plast",
        "pfirst")


@njit
def _insert_history(ids, start, nbr, hist, pairs, phist):
    n = ids.shape[0]
    inv = np.empty(n, np.int64)
    for a in range(n):
        inv[ids[a]] = a
    lost = 0
    for p in range(pairs.shape[0]):
        a = inv[pairs[p, 0]]
        b = inv[pairs[p, 1]]
        sgn = 1.0
        if a > b:
            a, b = b, a
            sgn = -1.0
        found = False
        for k in range(start[a], start[a + 1]):
            if nbr[k] == b:
                for q in range(3):
                    hist[k, q] = sgn * phist[p, q]
                hist[k, 3] = phist[p, 3]
                found = True
                break
        if not found:
            lost += 1
    return lost


def _capacity_bound(r, skin):
    rmin, rmax = float(r.min()), float(r.max())
    rc = 2.0 * rmax + skin
    per = ((rc + rmin) / (0.95 * rmin)) ** 3
    n = r.size
    return int(min(n * (n - 1) // 2, n * per / 2.0 + n)) + 16


def _warn_if_loaded(threads):
    """Warn when other jobs seem to hold the cores that ``threads`` would use: the threads of
    a step wait for each other at every parallel launch, and a waiting thread that spins keeps
    a descheduled partner off its core (many times slower than one thread)."""
    try:
        load = os.getloadavg()[0]
    except OSError:
        return
    ncpu = os.cpu_count() or 1
    if load > ncpu - threads + 1.5 or threads > ncpu:
        warnings.warn(f"Options.threads = {threads} on a machine with load average {load:.1f} "
                      f"on {ncpu} cores: the threads will wait for each other; use threads=1, "
                      "or set OMP_WAIT_POLICY=PASSIVE before starting Python (the threads then "
                      "open a parallel region per pass instead of spinning at barriers)",
                      RuntimeWarning, stacklevel=3)
        return True
    return False


def _check_initial_overlaps(scene, state, bound):
    """Raise ``InitialOverlapError`` (a ValueError) naming the pair when the initial state holds an overlap
    beyond ``Options.overlap_bound`` (the bound the run enforces at every step): it would
    otherwise stop at the first step with an ``OverlapError`` that blames the time step.
    Pairs by a k-d tree (scipy) with the periodic axes wrapped; the floor at s(t_0) and the
    lid as planes."""
    from scipy.spatial import cKDTree

    x = np.asarray(state.x, float)
    r = np.asarray(scene.radius, float)
    n = x.shape[0]
    box = scene.box
    lengths = np.array([box.lx, box.ly, box.lz], float)
    per = np.array(box.periodic, bool)
    if n >= 2:
        pos = x.copy()
        size = np.empty(3)
        for k in range(3):
            if per[k]:
                pos[:, k] = np.mod(pos[:, k], lengths[k])
                pos[pos[:, k] >= lengths[k], k] = 0.0
                size[k] = lengths[k]
            else:  # an open axis: a box so large that no image comes near
                pos[:, k] -= pos[:, k].min()
                size[k] = 2.0 * pos[:, k].max() + 8.0 * r.max() + 1.0
        pairs = cKDTree(pos, boxsize=size).query_pairs(2.0 * r.max(), output_type="ndarray")
        if len(pairs):
            d = pos[pairs[:, 0]] - pos[pairs[:, 1]]
            d -= np.where(per, lengths, 0.0) * np.round(d / np.where(per, lengths, 1.0))
            ri, rj = r[pairs[:, 0]], r[pairs[:, 1]]
            ov = (ri + rj - np.sqrt(np.sum(d * d, axis=1))) / np.minimum(ri, rj)
            k = int(np.argmax(ov))
            if ov[k] > bound:
                i, j = (int(v) for v in pairs[k])
                raise InitialOverlapError(
                    f"State.x is invalid: particles {i} and {j} overlap by {ov[k]:.3g} of the "
                    f"smaller radius at t = {state.t:g} s, above Options.overlap_bound = {bound:g}; allowed: overlaps "
                    "below the bound (soft spheres in contact overlap a little: a settled bed "
                    "by about 1e-3 of a radius)", t=state.t, particles=(i, j),
                    advice="move the particles apart (softdem.pour or prepare.insert), or raise "
                    "Options.overlap_bound")
    walls = []
    fl = scene.floor
    if fl is not None:
        s0 = fl.amplitude * math.sin(2.0 * math.pi * fl.frequency * state.t + fl.phase)
        walls.append(("the floor", (r - (x[:, 2] - s0)) / r))
    if scene.lid is not None:
        walls.append(("the lid", (r - (scene.lid - x[:, 2])) / r))
    for name, ov in walls:
        k = int(np.argmax(ov))
        if ov[k] > bound:
            raise InitialOverlapError(
                f"State.x is invalid: particle {k} overlaps {name} by {ov[k]:.3g} of its "
                f"radius at t = {state.t:g} s, above Options.overlap_bound = {bound:g}; allowed: "
                "overlaps below the bound", t=state.t, particles=(k,),
                advice=f"move the particle off {name}, or raise Options.overlap_bound")


class Simulation:
    """Hertz-Mindlin soft-sphere DEM of a Scene from a State (see README's protocol).

    Parameters
    ----------
    scene : Scene
    state : State
    options : Options or None
    """

    def __init__(self, scene: Scene, state: State, options: Options | None = None):
        if not isinstance(scene, Scene):
            raise ValueError(f"Simulation.scene = {scene!r}: allowed a softdem.Scene")
        if not isinstance(state, State) or state.n != scene.n:
            raise ValueError(f"Simulation.state: allowed a softdem.State with {scene.n} particles")
        options = Options() if options is None else options
        if not isinstance(options, Options):
            raise ValueError(f"Simulation.options = {options!r}: allowed softdem.Options or None")
        self.scene, self.options = scene, options
        _check_initial_overlaps(scene, state, options.overlap_bound)
        self._setup(scene, options)
        self._pack_state(state)
        self.t_origin = state.t
        self.prm = self.prm._replace(t0=float(self.t_origin))   # the floor's time: t_0 + k dt
        st = self._rebuild_initial()
        lost = _insert_history(self.ids, self.start, self.nbr, self.hist,
                               np.ascontiguousarray(state.pairs),
                               np.ascontiguousarray(state.pair_history))
        if lost:
            warnings.warn(f"{lost} contact histories of the State had no contact in the "
                          "neighbour list and were dropped", RuntimeWarning, stacklevel=2)
        # the first force evaluation must not alter the given history (its Coulomb check
        # sees full-step velocities): keep the history as given
        hist0, ph0 = self.hist.copy(), self.ph.copy()
        st = K.initial_forces(self._kernel_arrays(), self.prm, self.t_origin)
        self._raise_status(st)
        self.hist[:, :4] = hist0[:, :4]
        self.ph[:, :8] = ph0[:, :8]
        self.pfirst = self.plast.copy()
        self.dh[:] = 0.0
        self.dmax[:] = 0.0
        self.held_initial = self._held()

    # ------------------------------------------------------------------ set-up
    def _setup(self, scene, opts):
        r = scene.radius
        n = scene.n
        self.n = n
        rmax = float(r.max())
        t_r = scene.rayleigh_time()
        # the default: 0.2 Rayleigh times, or less when the contact damping's explicit
        # bound is smaller (restitution below about 0.3 with friction; see
        # contact.damping_time_step)
        dt_damp = damping_time_step(scene, opts.damping)
        self.dt_bound = min(0.2 * t_r, dt_damp)
        dt = opts.dt if opts.dt is not None else self.dt_bound
        if dt > 0.2 * t_r * (1 + 1e-9):
            warnings.warn(f"Options.dt = {dt:.3g} s exceeds 0.2 x the Rayleigh time "
                          f"({0.2 * t_r:.3g} s): contacts may be under-resolved",
                          RuntimeWarning, stacklevel=3)
        if dt > dt_damp * (1 + 1e-9):
            warnings.warn(f"Options.dt = {dt:.3g} s exceeds the explicit stability bound of "
                          f"the contact damping ({dt_damp:.3g} s, softdem.contact."
                          "damping_time_step): heavily damped contacts may chatter and the "
                          "energy ledger lose its second order; reduce the time step",
                          RuntimeWarning, stacklevel=3)
        self.dt = dt
        skin = opts.skin if opts.skin is not None else 0.25 * rmax
        self.skin = skin
        box = scene.box
        for name, L, p in (("lx", box.lx, box.periodic[0]), ("ly", box.ly, box.periodic[1]),
                           ("lz", box.lz, box.periodic[2])):
            if p and L < 2.0 * (2.0 * rmax + skin):
                raise ValueError(f"Scene.box.{name} = {L:g} is invalid for a periodic axis: "
                                 f"allowed >= 2 (2 R_max + skin) = {2 * (2 * rmax + skin):g} m "
                                 "(minimum image); reduce Options.skin or enlarge the box")
        self.threads = opts.threads if opts.threads is not None else 1
        self.threads = max(1, min(int(self.threads), numba.config.NUMBA_NUM_THREADS))
        if self.threads > 1:
            prefer_openmp()
        # one parallel region per call, its threads spinning at barriers, unless they failed
        # to meet or the cores are taken (a spinning thread then keeps a descheduled partner
        # off its core, and a launch per pass is faster)
        self._region = True
        self.failure = None
        self._one_thread_calls = 0      # calls left on one thread after a starved region
        if self.threads > 1 and _warn_if_loaded(self.threads):
            self._region = False
        nch = opts.chunks if opts.chunks is not None else self.threads
        self.rot = scene.frictional
        fm = scene.floor_material
        pp = pair_constants(scene.material, None, scene.material.restitution,
                            scene.material.friction, opts.damping)
        pf = pair_constants(scene.material, fm, fm.restitution, fm.friction, opts.damping)
        # the dissipation bins' edges (one 0 when off), then the stress bins' (_kernel.StepArrays)
        dedges = (np.zeros(1) if opts.dissipation_edges is None
                  else np.array(opts.dissipation_edges, dtype=np.float64))
        sedges = (np.zeros(0) if opts.stress_edges is None
                  else np.array(opts.stress_edges, dtype=np.float64))
        self.edges = np.concatenate((dedges, sedges))
        nbin = dedges.size - 1 if opts.dissipation_edges is not None else 0
        nsbin = max(0, sedges.size - 1)
        self.prm = K.make_params(dt, scene.gravity, skin, opts.overlap_bound, pp, pf,
                                 floor=scene.floor, lid=scene.lid, rotation=self.rot,
                                 clamp=opts.normal_clamp, nbin=nbin, nsbin=nsbin,
                                 rules=int(opts.contact_rules))
        self.box = np.array(box.lengths, dtype=np.float64)
        self.periodic = np.array(box.periodic, dtype=np.bool_)
        self.ncell = grid_shape(box.lengths, box.periodic, 2.0 * rmax + skin)
        cap = opts.neighbour_capacity or _capacity_bound(r, skin)
        self._alloc_list(cap)
        self.start = np.zeros(n + 1, np.int64)
        self.n_start = np.zeros(n + 1, np.int64)
        self.perm = np.zeros(n, np.int64)
        self.inv = np.zeros(n, np.int64)
        self.cell = np.zeros(n, np.int64)
        self.cstart = np.zeros(int(np.prod(self.ncell)) + 1, np.int64)
        self.tmp = np.zeros((n, NPA))
        self.bounds = np.zeros(nch + 1, np.int64)
        self.pbounds = np.array([(c * n) // nch for c in range(nch + 1)], np.int64)
        self.fb = np.zeros((nch, n, K.NB))
        self.pfb = np.zeros((n, 6))
        self.acc = np.zeros((nch, K.NACC))
        self.acc2 = np.zeros((2 * nch, 4))     # a slot per chunk and pass (_kernel._pass)
        self.dh = np.zeros((nch, max(1, nbin) + 3 * nsbin))
        self.diag = np.zeros((nch, 4))
        self.bad = np.full(2 * nch, -1, np.int64)
        self.dmax = np.zeros(2 * nch)
        self.xref = np.zeros((n, 3))
        self.counters = np.zeros(3, np.int64)
        self.led = np.zeros(K.NPOW)
        self.plast = np.zeros(K.NACC)
        self.pfirst = np.zeros(K.NACC)
        self.out = np.zeros(8)

    def _alloc_list(self, cap):
        self.nbr = np.zeros(cap, np.int64)
        self.hist = np.zeros((cap, NH))
        self.esrr = np.zeros(cap)
        self.esmm = np.zeros(cap)
        self.n_nbr = np.zeros(cap, np.int64)
        self.n_hist = np.zeros((cap, NH))

    def _grow_list(self, need):
        cap = int(need * 1.25) + 64
        old = (self.nbr, self.hist, self.esrr, self.esmm)
        self._alloc_list(cap)
        m = old[0].shape[0]
        self.nbr[:m], self.hist[:m], self.esrr[:m], self.esmm[:m] = old

    def _pack_state(self, state):
        sc = self.scene
        n = self.n
        m = sc.mass
        r = sc.radius
        self.pa = np.zeros((n, NPA))
        self.pa[:, 0:3] = state.x
        self.pa[:, 3:6] = state.v
        self.pa[:, 6:9] = state.w
        self.pc = np.zeros((n, NPC))
        self.pc[:, 0] = r
        self.pc[:, 1] = m
        self.pc[:, 2] = 1.0 / m
        self.pc[:, 3] = 1.0 / (0.4 * m * r ** 2)
        self.ph = np.zeros((n, NPH))
        self.ph[:, 0:4] = state.floor_history
        self.ph[:, 4:8] = state.lid_history
        self.ids = np.arange(n, dtype=np.int64)

    def _rebuild(self):
        return rebuild(self.pa, self.pc, self.ph, self.ids, self.xref, self.box,
                       self.periodic, self.ncell, self.skin, self.start, self.nbr,
                       self.hist, self.esrr, self.esmm, self.n_start, self.n_nbr,
                       self.n_hist, self.perm, self.inv, self.cell, self.cstart, self.tmp,
                       self.bounds)

    def _rebuild_initial(self):
        while True:
            need = self._rebuild()
            if need == 0:
                return 0
            self._grow_list(need)

    # ------------------------------------------------------------------ stepping
    @property
    def t(self):
        """Current simulated time [s]."""
        return self.t_origin + int(self.counters[0]) * self.dt

    @property
    def steps(self):
        return int(self.counters[0])

    def advance_to(self, t):
        """Integrate to the step-grid time nearest ``t`` [s] (t_0 + k dt, within 1e-6 dt;
        otherwise the first grid time after t).  Returns 0; raises a
        ``softdem.SimulationError`` subclass on numerical failure."""
        if not math.isfinite(float(t)):
            raise ValueError(f"advance_to(t = {t!r}): allowed a finite time >= the current "
                             f"{self.t!r} s")
        k = (float(t) - self.t_origin) / self.dt
        kr = round(k)
        target = int(kr) if abs(k - kr) < 1e-6 else int(math.ceil(k))
        nsteps = target - int(self.counters[0])
        if nsteps < 0:
            raise ValueError(f"advance_to(t = {t!r}): allowed t >= the current time {self.t!r}")
        if self.failure is not None:
            f = self.failure
            raise FailedSimulationError(
                f"this Simulation failed at t = {f.t:.6g} s ({type(f).__name__}: {f}) and does "
                "not step on", t=f.t, particles=f.particles,
                advice="continue from a checkpoint or a State saved before the failure, with "
                "the change the failure advised") from f
        if nsteps == 0:
            return 0
        try:
            self._advance(nsteps)
        except SimulationError as e:
            self.failure = e
            raise
        return 0

    def _advance(self, nsteps):
        # on one thread the serial kernel runs and numba's threads are never started
        par = self.threads > 1
        one = self._one_thread_calls > 0
        if par:
            prev = numba.get_num_threads()
            numba.set_num_threads(1 if one else self.threads)
        try:
            while nsteps > 0:
                mode = self._par_mode()
                if mode == K.REGION:
                    w0 = time.perf_counter()
                    st = K.advance_region(nsteps, self._kernel_arrays(), self.prm)
                    self._check_starved(time.perf_counter() - w0)
                else:
                    st = K.advance(mode, nsteps, self._kernel_arrays(), self.prm)
                nsteps -= int(self.out[K.O_DONE])
                if self.out[K.O_FALLBACK] != 0.0:
                    # the threads of one long region did not all start: one launch per pass
                    self._region = False
                if st == K.OVERFLOW:
                    need = int(self.out[K.O_NEED])
                    if need > 50 * self.n * self.n:
                        raise NeighbourOverflowError(
                            f"neighbour list needs {need} entries at t = {self.t:.6g} s; "
                            "the bed has collapsed or Options.skin is far too large",
                            t=self.t, advice=f"reduce Options.skin (now {self.skin:.3g} m)")
                    self._grow_list(need)
                    continue
                self._raise_status(st)
        finally:
            if par:
                numba.set_num_threads(prev)
            if one:
                self._one_thread_calls -= 1
        self._energy_watchdog()

    def _kernel_arrays(self):
        """The arrays of ``_kernel.advance`` / ``advance_region`` (a ``_kernel.StepArrays``)."""
        return K.StepArrays(self.pa, self.pc, self.ph, self.ids, self.xref, self.start, self.nbr,
                self.hist, self.esrr, self.esmm, self.n_start, self.n_nbr, self.n_hist,
                self.perm, self.inv, self.cell, self.cstart, self.tmp, self.bounds,
                self.pbounds, self.fb, self.pfb, self.acc, self.acc2, self.dh, self.diag,
                self.bad, self.dmax, self.box, self.periodic, self.ncell, self.edges,
                self.counters, self.led, self.plast, self.out)

    # a region whose threads waited at the barriers for more than this fraction of their time
    # had a second core the machine did not give (two threads are then slower than one); the
    # next STARVED_CALLS calls run on one thread, which changes no bit (the chunks fix the
    # arithmetic), then the region is tried again
    STARVED_FRACTION = 0.4
    STARVED_CALLS = 8
    STARVED_MIN_WALL = 0.05     # [s] shorter calls are not judged
    _pause_ns = None

    def _check_starved(self, wall):
        if wall < self.STARVED_MIN_WALL or self.out[K.O_FALLBACK] != 0.0:
            return
        if Simulation._pause_ns is None:
            pauses(1000)
            best = np.inf
            for _ in range(3):
                w0 = time.perf_counter()
                pauses(100_000)
                best = min(best, time.perf_counter() - w0)
            Simulation._pause_ns = best / 100_000 * 1e9
        waited = self.out[K.O_PAUSES] * Simulation._pause_ns * 1e-9 / (self.threads * wall)
        if waited > self.STARVED_FRACTION:
            self._one_thread_calls = self.STARVED_CALLS
            warnings.warn(f"the {self.threads} threads waited for each other {100 * waited:.0f}% "
                          f"of the time at t = {self.t:.6g} s (the machine does not give them "
                          f"{self.threads} cores): the next {self.STARVED_CALLS} calls run on one "
                          "thread, with the same arithmetic", RuntimeWarning, stacklevel=3)

    def _par_mode(self):
        """How the kernel runs the chunks (``_kernel``: SERIAL, LAUNCHES or REGION)."""
        if self.threads == 1 or self._one_thread_calls > 0:
            return K.SERIAL
        if self._region and self.fb.shape[0] == self.threads:
            return K.REGION
        return K.LAUNCHES

    def _raise_status(self, st):
        if st == K.OK:
            return
        t = self.t
        if st == K.STALL:
            raise ParallelStallError(
                f"a thread of the parallel step loop waited minutes at a barrier at "
                f"t = {t:.6g} s (the other thread never came): the state is mid-step and "
                "cannot be continued", t=t, advice="run with Options.threads = 1")
        if st == K.OVERLAP:
            a = int(self.out[K.O_A])
            b = int(self.out[K.O_B])
            ids = [int(self.ids[a])] + ([int(self.ids[b])] if b >= 0 else [])
            other = {-1: "the floor", -2: "the lid"}.get(b, f"particle {ids[-1]}")
            raise OverlapError(
                f"overlap {self.out[K.O_OVERLAP]:.3g} x radius between particle {ids[0]} and {other} "
                f"at t = {t:.6g} s exceeds Options.overlap_bound = {self.options.overlap_bound:g}",
                t=t, particles=ids, advice=self._overlap_advice(a, b))
        if st == K.NONFINITE:
            a = int(self.out[K.O_A])
            raise NonFiniteError(
                f"non-finite velocity of particle {int(self.ids[a])} at t = {t:.6g} s: the "
                "integration is unstable", t=t, particles=[int(self.ids[a])],
                advice=f"reduce Options.dt (now {self.dt:.3g} s)")
        raise RuntimeError(f"softdem kernel returned unknown status {st}")

    def _energy_watchdog(self):
        L = self.ledger
        e = np.zeros(5)
        growth = -L.residual
        scale = (abs(L.floor_work) + abs(L.lid_work) + abs(L.dissipated)
                 + abs(L.potential - self._pot0) + L.kinetic_translational
                 + L.kinetic_rotational + L.elastic + self._kin0 + 1e-300)
        if growth > self.options.energy_tolerance * scale:
            v = np.linalg.norm(self.pa[:, 3:6], axis=1)
            worst = [int(self.ids[i]) for i in np.argsort(v)[-3:][::-1]]
            raise EnergyGrowthError(
                f"the bed holds {growth:.3g} J more than the floor put in minus what was "
                f"dissipated, at t = {self.t:.6g} s ({growth / scale:.2%} of the energy "
                f"scale, tolerance {self.options.energy_tolerance:.2%}): the integration is "
                f"unstable; fastest particles {worst}", t=self.t, particles=worst,
                advice=f"reduce Options.dt (now {self.dt:.3g} s)")

    # a contact that took at least this many steps to reach its overlap was resolved in time:
    # its overlap is the physical one (Hertz), not a step's overshoot
    RESOLVED_STEPS = 3.0

    def _overlap_advice(self, a, b):
        """What to change for the overlap of internal particle ``a`` with ``b`` (a particle,
        -1 the floor, -2 the lid), from the overlap alpha the kernel reported and the
        velocities after the failed step.

        The impact speed is taken from the contact's energy, v0^2 = v_n^2 + (16/15) E*
        sqrt(R*) alpha^(5/2) / m*, and the elastic Hertz impact at v0 reaches
        alpha_max = (15 m* v0^2 / (16 E* sqrt(R*)))^(2/5) >= alpha.  The overlap grew over at
        least alpha / (v0 dt) steps (the approach is never faster than v0): from
        ``RESOLVED_STEPS`` on, the contact is resolved and the overlap is physical (raise
        ``Options.overlap_bound`` above alpha_max / R, or stiffen the material); below, one
        step overshot it (reduce ``Options.dt``; an overshooting step's repulsion inflates
        v_n, which only lowers the step count)."""
        pa, pc, t = self.pa, self.pc, self.t
        ra, ma = float(pc[a, 0]), float(pc[a, 1])
        if b >= 0:
            d = pa[a, 0:3] - pa[b, 0:3]
            per = self.periodic
            d = d - np.where(per, self.box, 0.0) * np.round(d / np.where(per, self.box, 1.0))
            dist = float(np.linalg.norm(d))
            rb, mb = float(pc[b, 0]), float(pc[b, 1])
            vn = float(np.dot(pa[a, 3:6] - pa[b, 3:6], d / dist)) if dist > 0 else 0.0
            rs, ms, rmin = ra * rb / (ra + rb), ma * mb / (ma + mb), min(ra, rb)
            es = 0.5 * self.prm.pp_e2
        else:
            fl = self.scene.floor
            vf = self._floor_now(t)[1] if (b == -1 and fl is not None) else 0.0
            vn = float(pa[a, 5]) - vf if b == -1 else -float(pa[a, 5])
            rs, ms, rmin = ra, ma, ra
            es = 0.5 * self.prm.pf_e2
        alpha = float(self.out[K.O_OVERLAP]) * rmin
        v0 = math.sqrt(vn * vn + 16.0 / 15.0 * es * math.sqrt(rs) * alpha ** 2.5 / ms)
        if v0 <= 0.0:
            return f"reduce Options.dt (now {self.dt:.3g} s)"
        amax = hertz_max_overlap(ms, rs, es, v0)
        grow = alpha / (v0 * self.dt)
        tc = hertz_contact_time(ms, rs, es, v0)
        if grow >= self.RESOLVED_STEPS:
            return (f"the overlap is physical: an elastic Hertz impact at {v0:.3g} m/s reaches "
                    f"{amax / rmin:.3g} of the radius ({amax:.3g} m), and this one grew over "
                    f"{grow:.0f} steps; raise Options.overlap_bound (now "
                    f"{self.options.overlap_bound:g}) above {amax / rmin:.3g}, or stiffen the "
                    "material (Material.youngs_modulus)")
        return (f"the overlap is a time-step artefact: one step overshot it (a Hertz contact "
                f"holding this overlap's energy lasts {tc:.3g} s, {tc / self.dt:.2g} steps); "
                f"reduce Options.dt (now {self.dt:.3g} s; aim for >= 20 steps per contact)")

    # ------------------------------------------------------------------ reading
    def _energies(self):
        e = np.zeros(5)
        _energies_kernel(self.pa, self.pc, self.ph, self.start, self.nbr, self.hist, self.esrr,
                   self.box, self.periodic, self.prm, self.t, e)
        return e

    def _held(self):
        e = self._energies()
        self._pot0 = e[2]
        self._kin0 = e[0] + e[1] + e[3] + e[4]
        return float(e.sum())

    @property
    def ledger(self) -> Ledger:
        """The energy ledger now (see ``softdem.Ledger``)."""
        e = self._energies()
        hd = 0.5 * self.dt
        f = [float(self.led[q] - hd * self.plast[q] + hd * self.pfirst[q]) for q in range(K.NPOW)]
        if self.counters[0] == 0:
            f = [0.0] * K.NPOW
        held = float(e.sum())
        diss = f[1] + f[2] + f[3] + f[4]
        return Ledger(floor_work=f[0], lid_work=0.0, dissipated_pp_normal=f[1],
                      dissipated_pp_tangential=f[2], dissipated_pf_normal=f[3],
                      dissipated_pf_tangential=f[4], kinetic_translational=float(e[0]),
                      kinetic_rotational=float(e[1]), potential=float(e[2]),
                      elastic=float(e[3] + e[4]), elastic_normal=float(e[3]),
                      elastic_tangential=float(e[4]), held=held,
                      held_initial=self.held_initial, dissipated=diss,
                      residual=f[0] - diss - (held - self.held_initial),
                      steps=int(self.counters[0]), rebuilds=int(self.counters[1]))

    @property
    def floor_force(self):
        """Vertical force of the floor on the particles at the last step [N]."""
        return float(self.plast[K.A_FFLOOR])

    @property
    def lid_force(self):
        """Vertical force of the lid on the particles at the last step [N] (<= 0)."""
        return float(self.plast[K.A_FLID])

    def _floor_now(self, t):
        """The floor's position and velocity [m, m/s] at the grid time t, as the kernel moves
        it (``ContactRules.EULER_FLOOR``: the sum of its steps)."""
        fl = self.scene.floor
        if self.prm.rules & int(ContactRules.EULER_FLOOR):
            zf, vf = K._floor_at(self.prm, float(t))
            return float(zf), float(vf)
        return float(fl.position(t)), float(fl.velocity(t))

    def _order(self):
        return np.argsort(self.ids, kind="stable")

    def sample(self) -> Sample:
        """A read-only Sample of the bed now (README's protocol)."""
        o = self._order()
        t = self.t
        x = self.pa[o, 0:3].copy()
        for a in range(2):
            if self.periodic[a]:
                L = self.box[a]
                x[:, a] = np.mod(x[:, a], L)
                x[:, a][x[:, a] >= L] = 0.0
        fl = self.scene.floor
        if fl is not None:
            zf, vf = self._floor_now(t)
            phase = (fl.frequency * t + fl.phase / (2 * math.pi)) % 1.0
        else:
            zf = vf = phase = 0.0
        arrs = dict(x=x, v=self.pa[o, 3:6].copy(), w=self.pa[o, 6:9].copy(),
                    m=self.pc[o, 1].copy(), r=self.pc[o, 0].copy())
        nbin, nsbin = self.prm.nbin, self.prm.nsbin
        if nbin > 0:
            arrs.update(dissipation=self.dh[:, :nbin].sum(axis=0),
                        dissipation_edges=self.edges[:nbin + 1].copy())
        if nsbin > 0:
            col = max(1, nbin)
            arrs.update(stress=self.dh[:, col:].sum(axis=0).reshape(3, nsbin),
                        stress_edges=self.edges[nbin + 1:].copy())
        for a in arrs.values():
            a.setflags(write=False)
        return Sample(t=t, phase=float(phase), floor_z=zf, floor_v=vf, box=tuple(self.box),
                      **arrs)

    def state(self) -> State:
        """The State now, with its contact history, in the original particle order."""
        o = self._order()
        pairs, hist = [], []
        ids = self.ids
        for a in range(self.n):
            for k in range(self.start[a], self.start[a + 1]):
                h = self.hist[k, :4]
                if h[3] != 0.0 or np.any(h[:3] != 0.0):
                    i, j = int(ids[a]), int(ids[self.nbr[k]])
                    if i < j:
                        pairs.append((i, j))
                        hist.append(h.copy())
                    else:
                        pairs.append((j, i))
                        hist.append(np.r_[-h[:3], h[3]])
        return State(x=self.pa[o, 0:3], v=self.pa[o, 3:6], w=self.pa[o, 6:9], t=self.t,
                     pairs=np.array(pairs, np.int64).reshape(-1, 2),
                     pair_history=np.array(hist).reshape(-1, 4),
                     floor_history=self.ph[o, 0:4], lid_history=self.ph[o, 4:8])

    # ------------------------------------------------------------------ persistence
    def save(self, path):
        """Write the full state to ``path`` (``.npz``, durable and atomic: ``softdem._storage``)
        so that ``Simulation.load`` continues bit-identically (same ``chunks``)."""
        meta = dict(format=_FORMAT, scene=self.scene.to_dict(), options=self.options.to_dict(),
                    dt=self.dt, t_origin=self.t_origin, held_initial=self.held_initial,
                    pot0=self._pot0, kin0=self._kin0)
        arrays = {k: getattr(self, k) for k in _DYN}
        atomic_savez(path, meta=np.array(json.dumps(meta)), radius=self.scene.radius,
                     density=self.scene.density, **arrays)

    @classmethod
    def load(cls, path) -> "Simulation":
        """Rebuild a Simulation written by ``save``.  A file that is not a valid softdem
        checkpoint (missing, corrupt, foreign, another engine's, arrays of the wrong shape,
        dtype or with non-finite values, particles overlapping beyond the bound) raises
        ``softdem.CheckpointError``."""
        spath = os.fspath(path)
        d = read_npz(spath, ("meta", "radius", "density") + _DYN)
        try:
            meta = json.loads(str(d["meta"]))
            fmt = meta.get("format")
        except (ValueError, TypeError, AttributeError) as e:
            raise CheckpointError(spath, f"its 'meta' entry is not the softdem header ({e})") from e
        if fmt not in (1, _FORMAT):
            raise CheckpointError(spath, f"format {fmt!r}; this softdem reads formats 1 and "
                                         f"{_FORMAT}")
        try:
            scene = Scene.from_dict(meta["scene"], d["radius"], d["density"])
            opts = Options.from_dict(meta["options"])
            t_origin, held0 = float(meta["t_origin"]), float(meta["held_initial"])
            pot0, kin0 = float(meta["pot0"]), float(meta["kin0"])
            dt = float(meta.get("dt", 0.2 * scene.rayleigh_time() if opts.dt is None
                                 else opts.dt))
        except (KeyError, TypeError, ValueError) as e:
            raise CheckpointError(spath, f"its header does not describe a scene and options "
                                         f"({type(e).__name__}: {e})") from e
        if not all(math.isfinite(v) for v in (t_origin, held0, pot0, kin0)) or not dt > 0:
            raise CheckpointError(spath, "its header holds a non-finite time or energy")
        self = cls.__new__(cls)
        self.scene, self.options = scene, opts
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            try:
                self._setup(scene, opts)
            except ValueError as e:
                raise CheckpointError(spath, str(e)) from e
        # the step the run was made with (a default may have changed since: checkpoints
        # written before the damping bound entered the default had 0.2 t_R)
        self.dt = dt
        self.prm = self.prm._replace(dt=float(self.dt))
        self._restore(spath, d, fmt)
        self.t_origin, self.held_initial = t_origin, held0
        self.prm = self.prm._replace(t0=t_origin)
        self._pot0, self._kin0 = pot0, kin0
        # the positions must be those of a run that this Options could have reached
        try:
            _check_initial_overlaps(scene, self.state(), opts.overlap_bound)
        except ValueError as e:
            raise CheckpointError(spath, str(e)) from e
        return self

    def _restore(self, path, d, fmt):
        """Set the dynamic arrays from the checkpoint's dict ``d``, each checked for shape,
        dtype and finiteness against the arrays ``_setup`` allocated."""
        n, nch = self.n, self.fb.shape[0]
        cap = d["nbr"].shape[0] if d["nbr"].ndim == 1 else -1
        npc = d["pc"].shape[1] if d["pc"].ndim == 2 and d["pc"].shape[1] <= NPC else NPC
        ndmax = d["dmax"].shape[0] if d["dmax"].shape in ((nch,), (2 * nch,)) else 2 * nch
        shapes = dict(pa=(n, NPA), pc=(n, npc), ph=(n, NPH), ids=(n,), xref=(n, 3),
                      start=(n + 1,), nbr=(cap,), hist=(cap, NH), esrr=(cap,), esmm=(cap,),
                      bounds=(nch + 1,), pbounds=(nch + 1,), fb=(nch, n, K.NB),
                      acc=(nch, K.NACC), dh=self.dh.shape, dmax=(ndmax,), counters=(3,),
                      led=(K.NPOW,), plast=(K.NACC,), pfirst=(K.NACC,))
        ints = ("ids", "start", "nbr", "bounds", "pbounds", "counters")
        if cap < 0:
            raise CheckpointError(path, f"entry 'nbr' has shape {d['nbr'].shape}; expected "
                                        "(capacity,)")
        arr = {k: checked(path, d, k, shapes[k], "i" if k in ints else "f") for k in _DYN}
        if not np.array_equal(np.sort(arr["ids"]), np.arange(n)):
            raise CheckpointError(path, "entry 'ids' is not a permutation of the particles")
        start = arr["start"]
        if start[0] != 0 or np.any(np.diff(start) < 0) or start[-1] > cap:
            raise CheckpointError(path, f"entry 'start' is not a neighbour list of capacity {cap}")
        used = arr["nbr"][:start[-1]]
        if used.size and (used.min() < 0 or used.max() >= n):
            raise CheckpointError(path, "entry 'nbr' names particles that do not exist")
        b = arr["bounds"]
        if b[0] != 0 or b[-1] != n or np.any(np.diff(b) < 0) or arr["counters"][0] < 0:
            raise CheckpointError(path, "entries 'bounds' or 'counters' are inconsistent")
        if not np.allclose(arr["pc"][:, 0], self.scene.radius[arr["ids"]], rtol=0, atol=0):
            raise CheckpointError(path, "entry 'pc' does not hold the scene's radii")
        if cap != self.nbr.shape[0]:
            self._alloc_list(cap)
        for k, v in arr.items():
            setattr(self, k, v)
        if self.pc.shape[1] < NPC:
            # written before the 'own' flags (neighbours.rebuild): 0 leaves each particle to
            # the second pass of a step until the next rebuild, which is always safe
            pc = np.zeros((n, NPC))
            pc[:, :self.pc.shape[1]] = self.pc
            self.pc = pc
        # the force buffers are clear between steps (_kernel._pass); a checkpoint written
        # before that rule holds the last step's forces, which nothing reads again
        self.fb[:] = 0.0
        # the second pass's ranges follow from the own flags (as set at the last rebuild;
        # checkpoints written before the late layer was shared hold other, valid ranges)
        K.split_late(self.bounds, self.pc, self.pbounds)
        if self.dmax.shape[0] != 2 * nch:
            # written when the step's two passes shared one slot per chunk: the largest
            # displacement is what counts, in any slot
            dmax = np.zeros(2 * nch)
            dmax[:self.dmax.shape[0]] = self.dmax
            self.dmax = dmax
        if fmt == 1:
            # G -> flag: a contact with a spring is taken as sticking; a contact that was
            # sliding then books one spurious +-H = (dt/2) F_t . v at its next transition
            self.hist[:, 4] = (self.hist[:, 3] != 0.0).astype(float)
            self.ph[:, 8] = (self.ph[:, 3] != 0.0).astype(float)
            self.ph[:, 9] = (self.ph[:, 7] != 0.0).astype(float)
            warnings.warn(f"{path}: a format-1 checkpoint (before the ledger's stick-slip "
                          "booking); the motion continues exactly, the ledger may carry "
                          "an O(dt) term per contact that was sliding when it was saved",
                          RuntimeWarning, stacklevel=3)

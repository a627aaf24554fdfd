"""Shared test configuration: a derandomised hypothesis profile in CI, no deadlines (numba);
the test oscillator, a stepper of the engine contract with an exact solution.

``oscillator`` is a third engine in miniature (the contract's names: Scene, Options, State,
Simulation, Sample, Ledger, SimulationError, FailedSimulationError, CheckpointError): N
independent harmonic oscillators in z of angular frequency ``Scene.omega`` [rad/s], advanced
on the step grid t = k dt by the exact rotation map, so that a resumed or chunked run can be
compared bit for bit and the ledger closes to round-off. It serves the driver's tests and is
the reference the conformance suite (tests/conformance) checks beside softdem and ed_bed.
"""
from __future__ import annotations

import os

# the layer the README advises for multi-thread softdem (under TBB the iterations of one
# parallel region need not run at the same time, so a long region with barriers may fall
# back on a loaded host); set before numba reads its configuration
os.environ.setdefault("NUMBA_THREADING_LAYER", "omp")

import dataclasses
import math
import types
from typing import Optional

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

settings.register_profile("ci", derandomize=True, deadline=None, max_examples=15,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", deadline=None, max_examples=15,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci" if os.environ.get("CI") else "dev")


# ------------------------------------------------------------------ the test oscillator
class SimulationError(RuntimeError):
    def __init__(self, message, t=None, particles=(), advice=""):
        super().__init__(f"{message}; {advice}" if advice else message)
        self.t, self.particles, self.advice = t, tuple(int(p) for p in particles), advice


class AmplitudeError(SimulationError):
    """An oscillator's |z| exceeded ``Options.bound``."""


class FailedSimulationError(SimulationError):
    """``advance_to`` after a named failure."""


class CheckpointError(ValueError):
    def __init__(self, path, why):
        super().__init__(f"not a valid oscillator checkpoint: {path}: {why}")
        self.path = path


def _bad(field, value, allowed):
    return ValueError(f"{field} = {value!r}: must be {allowed}")


@dataclasses.dataclass(frozen=True)
class Scene:
    n: int
    omega: float = 1.0                     # [rad/s]
    box: tuple = (0.08, 0.08, 1.0)         # [m], only for the Sample

    def __post_init__(self):
        if isinstance(self.n, bool) or not isinstance(self.n, (int, np.integer)) or self.n < 1:
            raise _bad("Scene.n", self.n, "an int >= 1")
        if not (isinstance(self.omega, (int, float)) and math.isfinite(self.omega)
                and self.omega > 0):
            raise _bad("Scene.omega", self.omega, "a finite float > 0 [rad/s]")


@dataclasses.dataclass(frozen=True)
class Options:
    dt: float = 1e-3                       # [s]
    bound: float = math.inf                # largest |z| before AmplitudeError

    def __post_init__(self):
        for name, ok in (("dt", lambda v: math.isfinite(v) and v > 0),
                         ("bound", lambda v: not math.isnan(v) and v > 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not ok(float(v)):
                raise _bad(f"Options.{name}", v, "a float > 0")


@dataclasses.dataclass(frozen=True)
class State:
    z: np.ndarray
    vz: np.ndarray
    t: float = 0.0
    steps: int = 0

    def __post_init__(self):
        for name in ("z", "vz"):
            a = np.array(getattr(self, name), dtype=np.float64, order="C")
            if a.ndim != 1:
                raise _bad(f"State.{name}", f"shape {a.shape}", "shape (N,)")
            if not np.all(np.isfinite(a)):
                raise _bad(f"State.{name}", "non-finite entries", "finite numbers")
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        if self.vz.shape != self.z.shape:
            raise _bad("State.vz", f"shape {self.vz.shape}", f"shape {self.z.shape}")
        if not math.isfinite(self.t):
            raise _bad("State.t", self.t, "a finite time [s]")

    @classmethod
    def from_arrays(cls, scene, z, vz=None, t=0.0):
        z = np.asarray(z, float)
        st = cls(z, np.zeros_like(z) if vz is None else vz, t)
        if st.z.shape != (scene.n,):
            raise _bad("State.z", f"shape {st.z.shape}", f"shape ({scene.n},)")
        return st


@dataclasses.dataclass(frozen=True)
class Sample:
    t: float
    phase: float
    floor_z: float
    floor_v: float
    x: np.ndarray
    v: np.ndarray
    w: np.ndarray
    m: np.ndarray
    r: np.ndarray
    box: tuple
    dissipation: Optional[np.ndarray] = None
    dissipation_edges: Optional[np.ndarray] = None


@dataclasses.dataclass(frozen=True)
class Ledger:
    floor_work: float
    lid_work: float
    dissipated_pp_normal: float
    dissipated_pp_tangential: float
    dissipated_pf_normal: float
    dissipated_pf_tangential: float
    kinetic_translational: float
    kinetic_rotational: float
    potential: float
    elastic: float
    held: float
    held_initial: float
    dissipated: float
    residual: float
    steps: int

    @property
    def flowed(self) -> float:
        return (abs(self.floor_work) + abs(self.lid_work) + self.dissipated
                + abs(self.held_initial))

    @property
    def residual_rel(self) -> float:
        return self.residual / self.flowed if self.flowed > 0 else 0.0

    def to_dict(self):
        d = dataclasses.asdict(self)
        d.update(flowed=self.flowed, residual_rel=self.residual_rel)
        return d


def _ro(a):
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


class Oscillators:
    """``Simulation(scene, state, options)`` of the oscillators; ``Oscillators.of(z, vz)``
    builds one from arrays with the default scene."""

    def __init__(self, scene, state, options=None):
        options = Options() if options is None else options
        for name, obj, typ in (("scene", scene, Scene), ("state", state, State),
                               ("options", options, Options)):
            if not isinstance(obj, typ):
                raise _bad(f"Simulation.{name}", type(obj).__name__, f"a {typ.__name__}")
        if state.z.shape != (scene.n,):
            raise _bad("State.z", f"shape {state.z.shape}", f"shape ({scene.n},)")
        self.scene, self.options = scene, options
        self.dt = options.dt
        self.z, self.vz = np.array(state.z), np.array(state.vz)
        self.steps = int(state.steps)
        self.t = float(state.t)
        self.failure = None
        self._e0 = self._energy()

    @classmethod
    def of(cls, z, vz, options=None, **scene):
        z = np.asarray(z, float)
        return cls(Scene(n=z.size, **scene), State(z, vz), options)

    def _energy(self):
        w = self.scene.omega
        return 0.5 * float(np.sum(w * w * self.z ** 2 + self.vz ** 2))

    def advance_to(self, t):
        if self.failure is not None:
            raise FailedSimulationError(
                f"advance_to after the failure at t = {self.failure.t}: {self.failure}",
                t=self.t, advice="build a new Simulation") from self.failure
        if not math.isfinite(t):
            raise _bad("advance_to.t", t, "a finite time [s]")
        w = self.scene.omega
        c, s = math.cos(w * self.dt), math.sin(w * self.dt)
        while self.t + self.dt <= t + 1e-15:
            self.z, self.vz = c * self.z + s / w * self.vz, -s * w * self.z + c * self.vz
            self.steps += 1
            self.t = self.steps * self.dt
            big = np.flatnonzero(np.abs(self.z) > self.options.bound)
            if big.size:
                self.failure = AmplitudeError(
                    f"|z| > {self.options.bound} at t = {self.t:.6g} s", t=self.t,
                    particles=big, advice="raise Options.bound")
                raise self.failure
        return 0

    def sample(self):
        n = self.z.size
        x = np.column_stack([np.full(n, 0.04), np.full(n, 0.04), 0.5 + 0.1 * self.z])
        v = np.column_stack([np.zeros(n), np.zeros(n), 0.1 * self.vz])
        return Sample(t=self.t, phase=(self.t * self.scene.omega / (2 * np.pi)) % 1.0,
                      floor_z=0.0, floor_v=0.0, x=_ro(x), v=_ro(v), w=_ro(np.zeros((n, 3))),
                      m=_ro(np.ones(n)), r=_ro(np.full(n, 0.006)), box=self.scene.box)

    @property
    def ledger(self):
        e = self._energy()
        return Ledger(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, e, 0.0, 0.0, 0.0, e, self._e0, 0.0,
                      -(e - self._e0), self.steps)

    def state(self):
        return State(self.z, self.vz, self.t, self.steps)

    def save(self, path):
        from studies.storage import write_npz
        write_npz(path, engine=np.array("oscillator"), format=np.array(1), z=self.z,
                  vz=self.vz, t=np.array(self.t), steps=np.array(self.steps),
                  e0=np.array(self._e0), n=np.array(self.scene.n),
                  omega=np.array(self.scene.omega), box=np.array(self.scene.box),
                  dt=np.array(self.options.dt), bound=np.array(self.options.bound))

    @classmethod
    def load(cls, path):
        import zipfile
        import zlib
        try:
            with np.load(path, allow_pickle=False) as d:
                if "engine" not in d.files or str(d["engine"]) != "oscillator":
                    raise CheckpointError(path, "it holds no 'engine' entry 'oscillator'")
                a = {k: np.array(d[k]) for k in d.files}
        except CheckpointError:
            raise
        except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error) as exc:
            raise CheckpointError(path, f"{type(exc).__name__}: {exc}") from None
        try:
            scene = Scene(n=int(a["n"]), omega=float(a["omega"]), box=tuple(a["box"].tolist()))
            state = State(a["z"], a["vz"], float(a["t"]), int(a["steps"]))
            self = cls(scene, state, Options(dt=float(a["dt"]), bound=float(a["bound"])))
        except (KeyError, ValueError, TypeError) as exc:
            raise CheckpointError(path, str(exc)) from None
        self._e0 = float(a["e0"])
        return self


oscillator = types.SimpleNamespace(
    __name__="oscillator", Scene=Scene, Options=Options, State=State, Simulation=Oscillators,
    Sample=Sample, Ledger=Ledger, SimulationError=SimulationError,
    FailedSimulationError=FailedSimulationError, CheckpointError=CheckpointError,
    AmplitudeError=AmplitudeError)


@pytest.fixture
def oscillators():
    """The ``Oscillators`` Simulation class (a fixture, so test modules need no imports)."""
    return Oscillators


@pytest.fixture
def oscillator_engine():
    """The oscillator 'engine module' (a namespace of the contract's names)."""
    return oscillator

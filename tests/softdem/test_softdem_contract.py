"""The engine contract (named failures with advice, checkpoints, refusal after a failure, the
ledger's energy scale, durable saves, validation on every construction path)."""
import json
import math
import os
import re
import stat
import zipfile

import numpy as np
import pytest

import softdem
from softdem import contact
from conftest import PAPER, two_spheres


def small_run(tmp_path, steps=50):
    m = softdem.Material(**PAPER, restitution=0.5, friction=0.5)
    scene, state = two_spheres(m, 0.006, 1000.0, 0.3, gap=1e-6)
    sim = softdem.Simulation(scene, state)
    sim.advance_to(steps * sim.dt)
    path = tmp_path / "run.npz"
    sim.save(path)
    return sim, path


# ------------------------------------------------------------------ 1. SimulationError
def test_simulation_error_carries_time_particles_and_advice():
    e = softdem.SimulationError("it broke", t=0.5, particles=[3, np.int64(4)],
                                advice="reduce Options.dt")
    assert isinstance(e, RuntimeError)
    assert e.t == 0.5 and e.particles == (3, 4) and e.advice == "reduce Options.dt"
    assert "reduce Options.dt" in str(e)          # the message includes the advice
    bare = softdem.SimulationError("x")
    assert bare.t is None and bare.particles == () and bare.advice == ""


def test_physical_overlap_advises_the_bound_not_the_step():
    """A head-on elastic pair at 6 m/s (paper material, R = 6 mm) reaches the Hertz overlap
    (15 m* v^2 / (16 E* sqrt(R*)))^(2/5) = 0.082 R, above the default bound 0.05: resolved by
    the default step, so the advice is Options.overlap_bound with the physical overlap."""
    m = softdem.Material(**PAPER, restitution=1.0, friction=0.0)
    v = 6.0
    scene, state = two_spheres(m, 0.006, 1000.0, v, gap=1e-4)
    sim = softdem.Simulation(scene, state)
    with pytest.raises(softdem.OverlapError) as e:
        sim.advance_to(1e-3)
    adv = e.value.advice
    assert "Options.overlap_bound" in adv and "Options.dt" not in adv
    ms, rs = scene.mass[0] / 2, 0.003
    es = m.youngs_modulus / (2 * (1 - m.poisson_ratio ** 2))
    amax = contact.hertz_max_overlap(ms, rs, es, v) / 0.006
    stated = float(re.search(r"reaches ([0-9.]+) of the radius", adv).group(1))
    # the impact speed is read off the contact's energy half a step late: 15% covers that
    assert stated == pytest.approx(amax, rel=0.15) and amax > 0.05


def test_overshooting_step_advises_a_smaller_step():
    """At dt = 2e-4 s the Hertz contact of a 3 m/s pair (1.9e-4 s) is one step: the overlap
    is an artefact of the step."""
    m = softdem.Material(**PAPER, restitution=0.9, friction=0.0)
    scene, state = two_spheres(m, 0.006, 1000.0, 3.0, gap=1e-4)
    with pytest.warns(RuntimeWarning):
        sim = softdem.Simulation(scene, state, softdem.Options(dt=2e-4))
    with pytest.raises(softdem.OverlapError) as e:
        sim.advance_to(0.01)
    assert "Options.dt" in e.value.advice and "overlap_bound" not in e.value.advice
    assert set(e.value.particles) == {0, 1}


# ------------------------------------------------------------------ 3. refusal after a failure
def test_failed_simulation_refuses_to_step_on():
    m = softdem.Material(**PAPER, restitution=0.9, friction=0.0)
    scene, state = two_spheres(m, 0.006, 1000.0, 3.0, gap=1e-4)
    with pytest.warns(RuntimeWarning):
        sim = softdem.Simulation(scene, state, softdem.Options(dt=2e-4))
    assert sim.failure is None
    with pytest.raises(softdem.OverlapError) as first:
        sim.advance_to(0.01)
    assert sim.failure is first.value
    steps = sim.steps
    for t in (sim.t, 0.02):
        with pytest.raises(softdem.FailedSimulationError) as later:
            sim.advance_to(t)
        assert later.value.__cause__ is first.value
        assert "OverlapError" in str(later.value) and later.value.t == first.value.t
    assert sim.steps == steps                     # nothing was stepped


# ------------------------------------------------------------------ 4. the ledger's scale
def test_ledger_flowed_and_relative_residual(tmp_path):
    sim, _ = small_run(tmp_path, steps=2000)
    L = sim.ledger
    flowed = abs(L.floor_work) + abs(L.lid_work) + L.dissipated + abs(L.held_initial)
    assert L.dissipated > 0 and L.flowed == flowed
    assert L.residual_rel == L.residual / flowed
    d = L.to_dict()
    assert d["flowed"] == L.flowed and d["residual_rel"] == L.residual_rel
    # a bed at rest without floor: nothing flowed, the relative residual is defined as 0
    sc = softdem.Scene(radius=[0.006], box=softdem.Box(0.1, 0.1, 0.1), gravity=0.0)
    rest = softdem.Simulation(sc, softdem.State.from_arrays(sc, [[0.05, 0.05, 0.05]]))
    rest.advance_to(10 * rest.dt)
    assert rest.ledger.flowed == 0.0 and rest.ledger.residual_rel == 0.0


# ------------------------------------------------------------------ 5. durable saves
def test_save_is_fsynced_renamed_and_mode_0644(tmp_path, monkeypatch):
    synced = []
    real = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: (synced.append(stat.S_ISDIR(os.fstat(fd).st_mode)),
                                                 real(fd)))
    old = os.umask(0o022)
    try:
        sim, path = small_run(tmp_path)
        sim.state().save(tmp_path / "state.npz")
    finally:
        os.umask(old)
    # per file: the data, then the folder that holds the new name
    assert synced == [False, True, False, True]
    for p in (path, tmp_path / "state.npz"):
        assert stat.S_IMODE(os.stat(p).st_mode) == 0o644
    assert sorted(os.listdir(tmp_path)) == ["run.npz", "state.npz"]   # no temporary left
    with np.load(path) as d:
        assert str(d["engine"]) == "softdem" and json.loads(str(d["meta"]))["format"] == 2
    os.umask(0o077)
    try:
        sim.save(path)
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600     # the umask is respected


# ------------------------------------------------------------------ 2. checkpoint errors
def _corruptions(path, tmp_path):
    raw = path.read_bytes()
    cases = {"missing": tmp_path / "nothing.npz"}
    cases["truncated"] = tmp_path / "truncated.npz"
    cases["truncated"].write_bytes(raw[: len(raw) // 2])
    flipped = bytearray(raw)
    with zipfile.ZipFile(path) as z:
        info = z.getinfo("pa.npy")
    at = info.header_offset + 30 + len(info.filename) + info.compress_size // 2
    flipped[at] ^= 0xFF
    cases["byte-flipped"] = tmp_path / "flipped.npz"
    cases["byte-flipped"].write_bytes(bytes(flipped))
    cases["foreign"] = tmp_path / "foreign.npz"
    np.savez(cases["foreign"], a=np.arange(3))
    cases["other engine"] = tmp_path / "ed_bed.npz"
    np.savez(cases["other engine"], engine=np.array("ed_bed"), meta=np.array("{}"),
             X=np.zeros((2, 3)))
    cases["old ed_bed"] = tmp_path / "ed_bed_old.npz"
    np.savez(cases["old ed_bed"], meta=np.array("{}"), X=np.zeros((2, 3)))
    with np.load(path) as d:
        good = {k: d[k] for k in d.files}
    for name, change in (("wrong shape", dict(pa=good["pa"][:1])),
                         ("non-finite", dict(pa=np.where(good["pa"] == good["pa"][0, 0],
                                                         np.nan, good["pa"]))),
                         ("wrong dtype", dict(ids=good["ids"].astype(np.float64) + 0.5)),
                         ("not json", dict(meta=np.array("not json"))),
                         ("overlapping", dict(pa=np.concatenate(
                             [good["pa"][:1], good["pa"][:1]], axis=0)))):
        p = tmp_path / (name.replace(" ", "_") + ".npz")
        np.savez(p, **{**good, **change})
        cases[name] = p
    return cases


def test_corrupt_or_foreign_checkpoints_are_named(tmp_path):
    _, path = small_run(tmp_path)
    for name, p in _corruptions(path, tmp_path).items():
        with pytest.raises(softdem.CheckpointError) as e:
            softdem.Simulation.load(p)
        err = e.value
        assert isinstance(err, ValueError) and err.path == str(p), name
        assert str(err).startswith(f"not a valid softdem checkpoint: {p}: "), name
        assert not isinstance(err, softdem.SimulationError), name
    assert softdem.Simulation.load(path).t > 0          # the good file still loads


def test_corrupt_state_files_are_named(tmp_path):
    sim, _ = small_run(tmp_path)
    good = tmp_path / "state.npz"
    sim.state().save(good)
    raw = good.read_bytes()
    bad = {"truncated": raw[: len(raw) // 3]}
    with np.load(good) as d:
        arrays = {k: d[k] for k in d.files}
    np.savez(tmp_path / "v.npz", **{**arrays, "state_v": arrays["state_v"][:1]})
    np.savez(tmp_path / "sim.npz", engine=np.array("ed_bed"), X=np.zeros((1, 3)))
    for name, data in bad.items():
        (tmp_path / f"{name}.npz").write_bytes(data)
    for p, why in ((tmp_path / "truncated.npz", "unreadable"), (tmp_path / "v.npz", "State.v"),
                   (tmp_path / "sim.npz", "ed_bed"), (tmp_path / "none.npz", "no such file")):
        with pytest.raises(softdem.CheckpointError, match=why):
            softdem.State.load(p)
    st = softdem.State.load(good)
    assert np.array_equal(st.x, sim.state().x)
    assert softdem.State.load(softdem.PAPER_BED_SETTLED).n > 0      # the shipped bed


# ------------------------------------------------------------------ 6. validation
def test_state_built_directly_is_validated():
    x = np.array([[0.05, 0.05, 0.05], [0.07, 0.05, 0.05]])
    z = np.zeros((2, 3))
    with pytest.raises(ValueError, match=re.escape("State.v has shape (1, 3); expected (2, 3) "
                                                   "for 2 particles")):
        softdem.State(x=x, v=np.zeros((1, 3)), w=z)
    for bad, field in ((np.array(x, complex), "State.x"), ([["a", "b", "c"]] * 2, "State.x"),
                       (np.where(x > 0.06, np.nan, x), "State.x")):
        with pytest.raises(ValueError, match=field):
            softdem.State(x=bad, v=z, w=z)
    with pytest.raises(ValueError, match="State.t"):
        softdem.State(x=x, v=z, w=z, t="soon")
    with pytest.raises(ValueError, match="State.pairs"):
        softdem.State(x=x, v=z, w=z, pairs=[[0.5, 1.0]], pair_history=np.zeros((1, 4)))
    with pytest.raises(ValueError, match="State.floor_history"):
        softdem.State(x=x, v=z, w=z, floor_history=np.zeros((1, 4)))
    # conversion: float64, C-contiguous, read-only copies
    xf = np.asfortranarray(x.astype(np.float32))
    st = softdem.State(x=xf, v=z, w=z)
    assert st.x.dtype == np.float64 and st.x.flags.c_contiguous and not st.x.flags.writeable
    assert st.x is not xf


def test_box_periodic_is_a_bool_or_three_bools():
    assert softdem.Box(0.1, 0.1, 0.1, periodic=True).periodic == (True, True, True)
    assert softdem.Box(0.1, 0.1, 0.1, periodic=False).periodic == (False, False, False)
    assert softdem.Box(0.1, 0.1, 0.1, periodic=np.array([True, False, True])).periodic == \
        (True, False, True)
    for bad in ((0, 0, "False"), (0, 0, 1), (True, True), "xyz", 1, None):
        with pytest.raises(ValueError, match="Box.periodic"):
            softdem.Box(0.1, 0.1, 0.1, periodic=bad)


@pytest.mark.parametrize("field, value", [
    ("threads", "two"), ("threads", math.nan), ("threads", 1.5), ("threads", True),
    ("chunks", "x"), ("neighbour_capacity", "x"), ("neighbour_capacity", [3]),
    ("dt", math.nan), ("dt", "1e-5"), ("skin", math.inf), ("overlap_bound", math.nan),
    ("overlap_bound", "x"), ("energy_tolerance", math.nan), ("normal_clamp", "False"),
    ("damping", ["standard"]), ("dissipation_edges", "ab"), ("dissipation_edges", [0, math.nan]),
])
def test_options_name_the_field(field, value):
    with pytest.raises(ValueError, match=f"Options.{field}"):
        softdem.Options(**{field: value})


def test_driven_floor_needs_a_frequency():
    """ed_bed's rule: f > 0 when A > 0; a floor at rest is A = 0 (any f >= 0)."""
    for f in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="Floor.frequency"):
            softdem.Floor(amplitude=0.001, frequency=f)
    assert softdem.Floor(amplitude=0.0, frequency=0.0).gamma == 0.0


def test_loaded_checkpoint_validates_against_its_options(tmp_path):
    """A checkpoint whose spheres overlap beyond the bound is not one this run could reach."""
    _, path = small_run(tmp_path)
    with np.load(path) as d:
        good = {k: d[k] for k in d.files}
    pa = good["pa"].copy()
    pa[1, 0:3] = pa[0, 0:3] + [0.011, 0.0, 0.0]       # 1 mm into each other: 1/6 of R
    np.savez(tmp_path / "deep.npz", **{**good, "pa": pa})
    with pytest.raises(softdem.CheckpointError, match="overlap"):
        softdem.Simulation.load(tmp_path / "deep.npz")


# ------------------------------------------------------------------ 7. samples
def test_sample_is_read_only_and_probes_do_not_change_the_trajectory(tmp_path):
    m = softdem.Material(**PAPER, restitution=0.5, friction=0.5)
    scene, state = two_spheres(m, 0.006, 1000.0, 0.3, gap=1e-6)
    a, b = softdem.Simulation(scene, state), softdem.Simulation(scene, state)
    for k in range(1, 41):
        a.advance_to(k * 10 * a.dt)
        s = a.sample()
        a.ledger
        a.state()
        for arr in (s.x, s.v, s.w, s.m, s.r):
            assert not arr.flags.writeable
    b.advance_to(400 * b.dt)
    sa, sb = a.sample(), b.sample()
    assert np.array_equal(sa.x, sb.x) and np.array_equal(sa.v, sb.v) and np.array_equal(sa.w, sb.w)
    assert a.ledger.to_dict() == b.ledger.to_dict()


def test_a_state_at_a_later_time_sees_the_floor_at_that_time():
    """The floor law depends on omega t + phi0 only: a run from t_0 with phase phi0 is the run
    from 0 with phase phi0 + omega t_0 (up to the round-off of the phase, ~1e-16 rad): the
    kernel's floor is at s(t_0 + k dt), not s(k dt)."""
    m = softdem.Material(**PAPER, restitution=0.5, friction=0.0)
    f, A, t0 = 50.0, 0.001, 0.0123
    out = []
    for t_start, phase in ((0.0, 2 * math.pi * f * t0), (t0, 0.0)):
        sc = softdem.Scene(radius=[0.006], material=m, gravity=9.81,
                           box=softdem.Box(0.05, 0.05, 0.2, periodic=(True, True, False)),
                           floor=softdem.Floor(A, f, phase))
        sim = softdem.Simulation(sc, softdem.State.from_arrays(sc, [[0.025, 0.025, 0.0075]],
                                                               t=t_start),
                                 softdem.Options(dt=1e-5))
        sim.advance_to(t_start + 0.05)
        out.append((sim.sample(), sim.ledger))
    (a, la), (b, lb) = out
    assert la.floor_work > 0                          # the floor threw the sphere
    np.testing.assert_allclose(b.x, a.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.v, a.v, rtol=0, atol=1e-9)
    assert lb.floor_work == pytest.approx(la.floor_work, rel=1e-9)

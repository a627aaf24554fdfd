"""The peer-code comparison (studies.peers): the LIGGGHTS dump parser, the shared profile code
path, the comparison arithmetic, and (slow, with liggghts installed) a short real comparison."""
import math
import shutil

import numpy as np
import pandas as pd
import pytest

from studies import peers
from studies.lab.fields import ProfileObserver

DT, A, F = 1e-5, 0.001, 100.0
BOX = (0.08, 0.08, 1.0)
COLS = ("id", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz")


def write_frame(fh, step, ids, x, v, w, fmt="%.17g", extra=False, zlo=-0.01):
    """One ``dump custom`` frame as LIGGGHTS writes it (rows in the order given)."""
    cols = list(COLS) + (["radius"] if extra else [])
    fh.write(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{len(ids)}\n"
             f"ITEM: BOX BOUNDS pp pp ff\n0 {BOX[0]}\n0 {BOX[1]}\n{zlo} {BOX[2]}\n"
             f"ITEM: ATOMS {' '.join(cols)} \n")
    for k in range(len(ids)):
        vals = [*x[k], *v[k], *w[k]] + ([0.006] if extra else [])
        fh.write(f"{ids[k]} " + " ".join(fmt % val for val in vals) + " \n")


def synthetic_state(rng, n=7):
    x = np.column_stack([rng.uniform(0, BOX[0], n), rng.uniform(0, BOX[1], n),
                         rng.uniform(0.005, 0.3, n)])
    return x, rng.normal(0, 0.3, (n, 3)), rng.normal(0, 20.0, (n, 3))


def test_dump_round_trip_time_and_floor_phase(tmp_path):
    # exact round trip at 17 significant digits, rows back in id order, an extra column
    # ignored; t = step dt from the start of in.vibrate and the floor from s = A sin(2 pi f t)
    rng = np.random.default_rng(3)
    path = tmp_path / "bed.dump"
    frames = {250: synthetic_state(rng), 347: synthetic_state(rng), 444: synthetic_state(rng)}
    perm = rng.permutation(7)
    with open(path, "w") as fh:
        for step, (x, v, w) in frames.items():
            write_frame(fh, step, perm + 1, x[perm], v[perm], w[perm], extra=True)
    out = list(peers.read_dump(path, dt=DT, amplitude=A, frequency=F))
    assert [s.t for s in out] == [250 * DT, 347 * DT, 444 * DT]
    for s, (x, v, w) in zip(out, frames.values()):
        np.testing.assert_array_equal(s.x, x)
        np.testing.assert_array_equal(s.v, v)
        np.testing.assert_array_equal(s.w, w)
        np.testing.assert_array_equal(s.r, np.full(7, 0.006))
        np.testing.assert_allclose(s.m, 1000.0 * np.pi * 0.012 ** 3 / 6, rtol=1e-14)
        assert s.box == (0.08, 0.08, 1.0) and s.dissipation is None
        assert not s.x.flags.writeable
    # step 250 at dt = 1e-5 is a quarter period of 100 Hz: floor at its top, at rest
    s0 = out[0]
    assert s0.phase == pytest.approx(0.25, abs=1e-12)
    assert s0.floor_z == pytest.approx(A, rel=1e-12)
    assert s0.floor_v == pytest.approx(0.0, abs=1e-12)
    s1 = out[1]                      # 3.47 ms: phase 0.347, s = A sin(2 pi 0.347)
    assert s1.phase == pytest.approx(0.347, abs=1e-12)
    assert s1.floor_z == pytest.approx(A * math.sin(2 * math.pi * 0.347), rel=1e-12)
    assert s1.floor_v == pytest.approx(A * 2 * math.pi * F * math.cos(2 * math.pi * 0.347), rel=1e-12)
    # selected steps only; a requested step that is absent is an error naming it
    assert [s.t for s in peers.read_dump(path, dt=DT, amplitude=A, frequency=F, steps=[347])] == [347 * DT]
    with pytest.raises(ValueError, match="not in the dump"):
        list(peers.read_dump(path, dt=DT, amplitude=A, frequency=F, steps=[347, 541]))


def test_dump_deck_format_and_wrapping(tmp_path):
    # the deck's own format ('%.6e' positions, '%.5e' velocities, '%.4e' spins) parses to the
    # floats of the printed digits; x, y outside the periodic box are wrapped as softdem wraps
    x = np.array([[-1.0e-4, 0.0805, 0.01], [0.04, 0.04, 0.02]])
    v = np.array([[0.1234567, -2.0, 3.0], [0.0, 0.0, -0.5]])
    w = np.array([[12.34567, 0.0, 1.0], [0.0, -7.0, 0.0]])
    path = tmp_path / "deck.dump"
    with open(path, "w") as fh:
        cols = list(COLS)
        fh.write(f"ITEM: TIMESTEP\n97\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp ff\n"
                 f"0 0.08\n0 0.08\n-0.01 1\nITEM: ATOMS {' '.join(cols)} \n")
        for k in range(2):
            fh.write(f"{k + 1} " + " ".join("%.6e" % a for a in x[k]) + " "
                     + " ".join("%.5e" % a for a in v[k]) + " "
                     + " ".join("%.4e" % a for a in w[k]) + " \n")
    (s,) = peers.read_dump(path, dt=DT, amplitude=A, frequency=F)
    assert s.v[0, 0] == float("%.5e" % 0.1234567) and s.w[0, 0] == float("%.4e" % 12.34567)
    assert s.x[0, 0] == pytest.approx(0.08 - 1e-4, abs=1e-15)
    assert s.x[0, 1] == pytest.approx(0.0005, abs=1e-15)
    assert np.all((s.x[:, :2] >= 0) & (s.x[:, :2] < 0.08))
    assert s.x[1, 2] == 0.02


def test_liggghts_samples_give_the_softdem_profile_exactly(tmp_path):
    # a real softdem run (30 spheres bouncing on the vibrating floor of the deck's scene
    # material) sampled every 97 steps; the same states written as a dump and parsed: the
    # Samples agree field by field and ProfileObserver gives the identical table (same code)
    import softdem
    rng = np.random.default_rng(5)
    n = 30
    ref = peers.softdem_equivalent(A, F)
    scene = softdem.Scene(radius=np.full(n, 0.006), density=1000.0, material=ref.material,
                          box=softdem.Box(*BOX, periodic=(True, True, False)), floor=ref.floor)
    x = np.column_stack([rng.uniform(0, 0.08, n), rng.uniform(0, 0.08, n), 0.007 + 0.013 * np.arange(n)])
    state = softdem.State.from_arrays(scene, x=x, v=rng.normal(0, 0.3, (n, 3)),
                                      w=rng.normal(0, 10.0, (n, 3)))
    sim = softdem.Simulation(scene, state, softdem.Options(dt=DT, skin=0.002))
    ours, path = [], tmp_path / "same.dump"
    with open(path, "w") as fh:
        for k in range(1, 41):
            sim.advance_to(97 * k * DT)
            s = sim.sample()
            ours.append(s)
            perm = rng.permutation(n)
            write_frame(fh, sim.steps, perm + 1, s.x[perm], s.v[perm], s.w[perm])
    theirs = list(peers.read_dump(path, dt=DT, amplitude=A, frequency=F))
    assert len(theirs) == len(ours)
    for a, b in zip(ours, theirs):
        assert (a.t, a.phase, a.floor_z, a.floor_v, a.box) == (b.t, b.phase, b.floor_z, b.floor_v, b.box)
        for name in ("x", "v", "w", "m", "r"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    edges = np.linspace(-A - 1e-9, 0.4, 41)

    def table(samples):
        obs = ProfileObserver(edges, 0.08 * 0.08, n_phase=4, block_samples=4, n_blocks=5)
        for s in samples:
            obs.observe(s)
        return obs.table()

    t_ours, t_theirs = table(ours), table(theirs)
    assert t_ours["n"].sum() > 0 and np.isfinite(t_ours["T"]).any()
    pd.testing.assert_frame_equal(t_ours, t_theirs, check_exact=True)


def test_recording_steps_follow_the_deck():
    # in.vibrate: neq = round(tequil/dt) steps, then nrec; dumps on multiples of dumpevery
    st = peers.recording_steps(1e-5, 0.5, 1.0, 97)
    assert st[0] == 50052 and st[0] % 97 == 0 and st[0] > 50000
    assert st[-1] <= 150000 < st[-1] + 97
    assert np.all(np.diff(st) == 97)


def test_insertion_seed_rewrites_only_the_pour(tmp_path):
    # another packing: in.settle's insert/pack seed replaced, every other line as shipped
    deck = peers.copy_deck(tmp_path / "deck")
    before = (deck / "in.settle").read_text().splitlines()
    assert any(f"insert/pack seed {peers.DECK_SEED}" in line for line in before)
    peers.liggghts.set_insertion_seed(deck, 67867967)
    after = (deck / "in.settle").read_text().splitlines()
    changed = [(a, b) for a, b in zip(before, after) if a != b]
    assert len(after) == len(before) and len(changed) == 1
    assert "insert/pack seed 67867967 " in changed[0][1]
    assert all(p > 10000 and all(p % k for k in range(2, int(p ** 0.5) + 1))
               for p in peers.PACKING_SEEDS)
    for bad in (49979688, 9973, True, 4.9979687e7):
        with pytest.raises(ValueError, match="seed"):
            peers.settle_liggghts(bad, work=tmp_path)


def test_missing_liggghts_names_the_package(monkeypatch, tmp_path):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(peers.LiggghtsMissing, match="apt-get install -y liggghts"):
        peers.run_liggghts(work=tmp_path)
    assert not any(tmp_path.iterdir())          # nothing written


def test_compare_tables_z_scores():
    a = pd.DataFrame({"z": [0.0, 1.0, 2.0], "eta": [0.6, 0.5, 0.1], "eta_se": [0.03, 0.0, 0.01],
                      "Ek": [1.0, 2.0, 3.0], "Ek_se": [0.1, 0.1, 0.1],
                      "T": [1.0, 1.0, 1.0], "T_se": [0.0, 0.0, 0.0]})
    b = a.iloc[:2].copy()
    b["eta"] = [0.56, 0.5]
    b["eta_se"] = [0.04, 0.0]
    out = peers.compare_tables(a, b)
    assert out["eta_diff"][0] == pytest.approx(0.04) and out["eta_z"][0] == pytest.approx(0.8)
    assert np.isnan(out["eta_z"][1])             # no standard error: no z-score
    assert np.isnan(out["eta_liggghts"][2])      # padded bin
    s = peers.summarise(out, {"softdem": (0.1, 0.001), "liggghts": (0.1, 0.001)})
    assert s["dense_bins"] == 2 and s["max_abs_z_dense"]["eta"] == pytest.approx(0.8)
    with pytest.raises(ValueError, match="different height bins"):
        peers.compare_tables(a, b.assign(z=[0.0, 1.5]))


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("liggghts") is None, reason="liggghts not installed")
@pytest.mark.skipif(not (peers.PEER_DECK / "in.vibrate").is_file(),
                    reason="the LIGGGHTS deck (studies/data/liggghts) is missing")
def test_short_real_comparison_agrees_in_the_dense_region(tmp_path):
    # ~5 min: LIGGGHTS settles 1 s, both codes vibrate 0.3 s + 0.5 s at 1 mm / 100 Hz from the
    # same settled bed. Tolerances, for the dense region (mean eta >= 0.5):
    # - Ek and T within 6 combined standard errors in every bin and within 2 in >= 80% of
    #   them: same normal law, material and step; the tangential rules differ (peers'
    #   docstring: 3-50% in the tangential impulse of single oblique impacts), which over 2 s
    #   showed as <= 4.5 SE (+10% Ek, T in the first layer on the floor, 96-98% of bins within
    #   2 SE); 0.5 s gives fewer, noisier blocks, hence 6 rather than 4.5;
    # - the centre of mass within 4 SE (2 s: -0.9 SE);
    # - eta not by SE but its dense-region mean within 0.01 (2 s: 3e-4): the bed hardly
    #   rearranges (0.3 d rms in 2 s), so per-bin eta is the frozen layering of each run's
    #   packing (up to 14 within-run SE apart per bin), not a model difference.
    table, summary, profiles = peers.compare_liggghts(
        transient=0.3, duration=0.5, tsettle=1.0, work=tmp_path, progress=False)
    assert summary["dense_bins"] >= 40
    for c in ("Ek", "T"):
        assert summary["max_abs_z_dense"][c] < 6, c
        assert summary["within_2se_dense"][c] >= 0.8, c
    assert abs(summary["zcm"]["z"]) < 4
    em = summary["eta_dense_mean"]
    assert abs(em["softdem"] - em["liggghts"]) < 0.01


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("liggghts") is None, reason="liggghts not installed")
@pytest.mark.skipif(not (peers.PEER_DECK / "in.vibrate").is_file(),
                    reason="the LIGGGHTS deck (studies/data/liggghts) is missing")
def test_one_drive_of_the_grid_agrees_in_liggghts_mode(tmp_path):
    # ~3 min on one core: the grid's code path (ensemble.Case, run_case, analyse_drive) at
    # 2 mm / 20 Hz, the thrown bed, whose correlation times are short (tau_int of Ek and
    # zcm 0.01-0.03 s in the 3 s grid runs), so that 1 s of recording holds >= 4 blocks of
    # 5 tau_int: LIGGGHTS's deck packing settled 1 s, 0.3 s + 1 s, LIGGGHTS against softdem
    # with LIGGGHTS's five rules from the same settled bed.
    # Asserted: the centre of mass, the bed's Ek and T / Ek within 4 combined block standard
    # errors. One packing has only its block errors, from 4-8 blocks: the z-score then has a
    # Student t tail with few degrees of freedom (P(|t_5| > 4) = 1%), hence 4, not 2; the
    # grid (3 packings x 3 s) is where the 2 SE criterion is judged.
    from studies.peers import ensemble
    kw = dict(transient=0.3, duration=1.0, tsettle=1.0)
    cases = [ensemble.Case("liggghts", 0.002, 20.0, peers.DECK_SEED, **kw),
             ensemble.Case("softdem", 0.002, 20.0, peers.DECK_SEED, rules="liggghts", **kw)]
    stems = [ensemble.run_case(c, tmp_path) for c in cases]
    assert ensemble.run_case(cases[0], tmp_path) == stems[0]      # cached: not run again
    an = ensemble.analyse_drive(stems)
    assert (an["runs"]["blocks"] >= 4).all() and an["factor_achieved"] >= 5
    cmp = an["compare"]["softdem:liggghts"]["bed"]
    for q in ("zcm", "Ek", "T_over_Ek"):
        assert abs(cmp[q]["z_block"]) < 4, (q, cmp[q])

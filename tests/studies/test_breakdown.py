"""The breakdown map's axes, boundary interpolation and runner (cache, serial, dask)."""
import dataclasses
import math

import numpy as np
import pytest

from studies.experiments.breakdown import study as bd
from studies.lab.autocorrelation import integrated_autocorrelation_time, period_means


def test_depth_axis_gives_the_papers_bed_and_its_fractions():
    # N = round(N_L Lx Ly / d^2) with Lx Ly / d^2 = 0.0064 / 1.44e-4 = 44.44
    assert bd.layers_to_n(32.4) == 1440
    assert bd.layers_to_n(0.5) == 22 and bd.layers_to_n(1) == 44
    with pytest.raises(ValueError, match="layers"):
        bd.layers_to_n(0)
    bed = bd.map_bed(0.25, 32.4, "A1mm_f22.3")
    assert bed.n == 1440 and bed.restitution == 0.25
    assert bed.Gamma == pytest.approx(2.0, rel=0.01)          # the bed thrown as a whole
    with pytest.raises(ValueError, match="drive"):
        bd.map_bed(0.9, 1, "nope")


def test_map_axes_are_the_issues():
    assert bd.MAP["restitution"] == (0.99, 0.95, 0.9, 0.8, 0.7, 0.5, 0.25)
    assert bd.MAP["layers"] == (0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.4)
    assert len(bd._grid(bd.MAP)) == 7 * 7 * 3


def test_crossing_exact_on_errors_linear_in_log_depth():
    # err = 0.05 + 0.1 ln(N_L): crosses 0.1 at N_L = e^0.5 and 0.2 at e^1.5, exactly
    L = np.array([0.5, 1, 2, 4, 8, 16, 32.4])
    err = 0.05 + 0.1 * np.log(L)
    err[0] = 0.0   # below the level: the linear law is only used between crossing points
    for level, expect in ((0.1, math.exp(0.5)), (0.2, math.exp(1.5))):
        Ls, se, kind = bd.crossing(L, err, np.zeros(7), level)
        assert kind == "crossed" and Ls == pytest.approx(expect, rel=1e-12) and se == 0
    assert bd.crossing(L, np.full(7, 0.5), np.zeros(7), 0.1)[2] == "never"
    Ls, _, kind = bd.crossing(L, np.full(7, 0.01), np.zeros(7), 0.1)
    assert kind == "beyond" and Ls == pytest.approx(32.4)


def test_crossing_finds_the_window_on_both_sides():
    # a Knudsen gas fails on the dilute side too: err 0.3, 0.05, 0.3 at N_L = 1, 2, 4 holds
    # within 10% between 2^(1 -/+ 0.2) exactly (linear in log2 N_L on each side)
    L, err = np.array([1.0, 2.0, 4.0]), np.array([0.3, 0.05, 0.3])
    hi, _, k1 = bd.crossing(L, err, np.zeros(3), 0.1, "deep")
    lo, _, k2 = bd.crossing(L, err, np.zeros(3), 0.1, "dilute")
    assert (k1, k2) == ("crossed", "crossed")
    assert hi == pytest.approx(2 ** 1.2, rel=1e-12) and lo == pytest.approx(2 ** 0.8, rel=1e-12)


def test_crossing_se_is_the_linear_propagation():
    # compare the propagated SE with finite differences of the crossing in each error
    L, err, s = np.array([1.0, 4.0]), np.array([0.05, 0.3]), np.array([0.01, 0.02])
    Ls, se, _ = bd.crossing(L, err, s, 0.1)
    h = 1e-7
    d0 = (bd.crossing(L, err + [h, 0], s, 0.1)[0] - Ls) / h
    d1 = (bd.crossing(L, err + [0, h], s, 0.1)[0] - Ls) / h
    assert se == pytest.approx(math.hypot(d0 * s[0], d1 * s[1]), rel=1e-5)


def test_autocorrelation_time_of_an_ar1_series():
    # x_t = rho x_{t-1} + noise has tau_int = (1 + rho) / (1 - rho) = 9 at rho = 0.8; the
    # estimate from 2e5 values has a relative error ~ sqrt(2 (2M+1) / n) ~ 3%: 10% allowed
    rng = np.random.default_rng(1)
    n, rho = 200_000, 0.8
    noise = rng.normal(size=n)
    x = np.empty(n)
    x[0] = 0
    for i in range(1, n):
        x[i] = rho * x[i - 1] + noise[i]
    tau, window = integrated_autocorrelation_time(x, dt=0.5)
    assert tau == pytest.approx(9 * 0.5, rel=0.1)
    assert window >= 5 * tau * 0.99
    with pytest.raises(ValueError, match="x"):
        integrated_autocorrelation_time([1.0, np.nan, 2, 3])
    np.testing.assert_allclose(period_means(np.arange(7.0), 3), [1.0, 4.0])


TINY = dataclasses.replace(bd.QUICK_STATISTICS, transient=0.2, min_duration=0.6, max_duration=0.6,
                           wall_cap=30.0, groups_min=2, groups_target=2, max_groups=4)
TINY_AXES = {"restitution": (0.9,), "layers": (0.5,), "drives": ("A1mm_f50",)}


def test_map_runs_serially_caches_and_reports_every_closure(tmp_path):
    import kinetic
    table, bounds, _ = bd.breakdown(TINY_AXES, stats=TINY, out=tmp_path, max_workers=0,
                                    progress=False, n_boot=20)
    sets = list(getattr(kinetic, "CLOSURE_SETS", ["paper", "dense"]))
    assert sorted(table["closure"]) == sorted(sets)
    row = table.iloc[0]
    assert row["N"] == 22 and row["tc"] == 1e-6
    assert 0 <= row["tc_fraction"] < 0.05 and row["collisions"] > 0
    for c in ("err_T", "err_n", "err_T_se", "err_eos", "err_gamma", "Kn_floor", "nu_tcontact",
              "T/Ek"):
        assert np.isfinite(row[c]), c
    # T removes the phase-locked motion from Ek: never larger than it (up to its SE)
    assert row["T/Ek"] <= 1.02
    assert (tmp_path / "breakdown.parquet").exists() and (tmp_path / "boundaries.csv").exists()
    # a second run reads every case from the cache: identical numbers
    again, _, _ = bd.breakdown(TINY_AXES, stats=TINY, out=tmp_path, max_workers=0,
                               progress=False, n_boot=20)
    np.testing.assert_array_equal(again["err_T"].to_numpy(), table["err_T"].to_numpy())


def test_map_runs_on_a_dask_local_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        table, _, _ = bd.breakdown(TINY_AXES, stats=TINY, out=tmp_path,
                                   executor=client.get_executor(), progress=False, n_boot=5)
    assert len(table) >= 2 and np.isfinite(table["err_T"]).all()
    assert (tmp_path / "cases").is_dir() and any((tmp_path / "cases").glob("*.parquet"))

"""The error bars of the peer comparison (studies.peers.statistics, studies.peers.ensemble):
tau_int of a driven series, block sizing, the block jackknife and the pooling of packings,
against exact answers for AR(1) series and hand-computed values."""
import math

import numpy as np
import pytest
from scipy.signal import lfilter

from studies.peers import ensemble
from studies.peers.statistics import (Pooled, autocorrelation_time, block_groups,
                                      block_jackknife, block_samples, phase_detrended, pool,
                                      z_score)


def ar1(rng, phi, n, reps=None):
    """Stationary AR(1) of unit variance, x_k = phi x_{k-1} + sqrt(1 - phi^2) e_k;
    tau_int = (1 + phi) / (1 - phi) samples."""
    shape = (n,) if reps is None else (reps, n)
    e = rng.standard_normal(shape)
    x0 = rng.standard_normal(() if reps is None else (reps, 1))
    zi = phi * x0 if reps is None else phi * x0
    return lfilter([math.sqrt(1 - phi * phi)], [1.0, -phi], e, axis=-1,
                   zi=np.atleast_1d(zi) if reps is None else zi)[0]


def var_mean_ar1(phi, m):
    """Exact variance of the mean of m consecutive values of the unit-variance AR(1):
    (1/m) [(1 + phi)/(1 - phi) - 2 phi (1 - phi^m) / (m (1 - phi)^2)]."""
    return ((1 + phi) / (1 - phi) - 2 * phi * (1 - phi ** m) / (m * (1 - phi) ** 2)) / m


def test_phase_detrending_recovers_the_tau_int_of_ar1_under_a_drive():
    # AR(1), phi = 0.8: tau_int = 9 samples exactly; added, a periodic response 3x its
    # standard deviation sampled as the dumps sample the drive (phase += 0.097 per sample).
    # Sokal's estimator has a relative error ~ sqrt(2 (2M + 1) / n) = 3% at M = 5 tau,
    # n = 2e5, and 32 phase bins leave a residual of the periodic part of 1.4% of the
    # variance: 12% is 4 standard errors. Without the detrending the periodic part's
    # variance (4.5x the noise's) hides the correlation: tau comes out < half of 9.
    rng = np.random.default_rng(11)
    n, phi = 200_000, 0.8
    phase = (np.arange(n) * 0.097 + 0.3) % 1.0
    x = ar1(rng, phi, n) + 3.0 * np.sin(2 * np.pi * phase) + 1.5 * np.cos(4 * np.pi * phase) ** 3
    dt = 0.97e-3
    tau = autocorrelation_time(x, phase, dt, n_phase=32)
    assert tau == pytest.approx(9 * dt, rel=0.12)
    assert autocorrelation_time(x, phase, dt, n_phase=1) < 0.5 * 9 * dt
    # the detrended series has zero mean in every phase bin
    y = phase_detrended(x, phase, 32)
    k = (phase * 32).astype(int)
    np.testing.assert_allclose(np.bincount(k, y) / np.bincount(k), 0, atol=1e-12)
    with pytest.raises(ValueError, match="phase"):
        phase_detrended(x, phase[:-1])
    with pytest.raises(ValueError, match="phase"):
        phase_detrended(x[:3], [0.1, 0.5, 1.0])


def test_block_sizing_and_groups():
    # 5 x 12.3 ms at 0.97 ms per sample: 63.4 -> 64 samples; an exact multiple stays exact
    assert block_samples(0.0123, 0.97e-3) == 64
    assert block_samples(0.02, 0.001, factor=5) == 100
    assert block_samples(1e-6, 1.0) == 1
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="tau"):
            block_samples(bad, 1e-3)
    with pytest.raises(ValueError, match="dt"):
        block_samples(0.01, 0.0)
    g = block_groups(103, 10)
    assert len(g) == 10 and sum(len(x) for x in g) == 103
    np.testing.assert_array_equal(np.concatenate(g), np.arange(103))
    assert {len(x) for x in g} == {10, 11}
    with pytest.raises(ValueError, match="need at least 2"):
        block_groups(19, 10)


def test_jackknife_of_a_mean_is_the_block_standard_error():
    # for equal blocks, theta_(i) = (n xbar - m b_i) / (n - m): the jackknife SE is exactly
    # std(block means, ddof = 1) / sqrt(n_blocks)
    rng = np.random.default_rng(2)
    x = rng.normal(size=120)
    groups = block_groups(x.size, 12)
    blocks = np.array([x[g].mean() for g in groups])

    def mean_of(keep):
        return np.concatenate([x[g] for g, k in zip(groups, keep) if k]).mean()

    full, se = block_jackknife(mean_of, len(groups))
    assert full == pytest.approx(x.mean(), rel=1e-14)
    assert se == pytest.approx(blocks.std(ddof=1) / math.sqrt(len(groups)), rel=1e-12)
    # an array statistic is jackknifed element by element, NaN left out
    f2, s2 = block_jackknife(lambda keep: np.array([mean_of(keep), np.nan]), len(groups))
    assert f2[0] == pytest.approx(full) and s2[0] == pytest.approx(se) and np.isnan(s2[1])
    with pytest.raises(ValueError, match="n_blocks"):
        block_jackknife(mean_of, 1)


def test_block_error_of_ar1_matches_its_exact_expectation():
    # blocks of 5 tau_int: for a stationary series cut into nb equal blocks of m values,
    # E[se_block^2] = (V(m) - V(n)) / (nb - 1) exactly, V(m) the variance of a mean of m
    # values (var_mean_ar1). Over 400 replicas the mean of se^2 has a relative error
    # sqrt(2 / (nb - 1) / 400) = 0.8% (nb = 89): 4% is 5 standard errors. Blocks of 5 tau
    # see 90% of the true variance of the mean V(n); the spread of 400 replica means agrees
    # with V(n) to its own error sqrt(2 / 399) = 7% (3 sigma: 21%).
    rng = np.random.default_rng(7)
    phi, n, reps = 0.8, 4005, 400
    m = block_samples((1 + phi) / (1 - phi), 1.0)           # 45 samples
    x = ar1(rng, phi, n, reps)
    groups = block_groups(n, m)
    nb = len(groups)
    assert m == 45 and nb == 89 and all(len(g) == m for g in groups)
    se2 = np.array([np.var([r[g].mean() for g in groups], ddof=1) / nb for r in x])
    expect = (var_mean_ar1(phi, m) - var_mean_ar1(phi, n)) / (nb - 1)
    assert se2.mean() == pytest.approx(expect, rel=0.04)
    assert 0.88 < expect / var_mean_ar1(phi, n) < 0.92
    assert np.var(x.mean(axis=1), ddof=1) == pytest.approx(var_mean_ar1(phi, n), rel=0.21)


def test_pool_of_packings_by_hand():
    # three packings: mean 2, spread sd 1 -> se_spread 1/sqrt(3); block SEs 0.3, 0.4, 1.2:
    # se_block = sqrt(0.09 + 0.16 + 1.44) / 3 = 1.3 / 3; se = the larger
    p = pool([1.0, 2.0, 3.0], [0.3, 0.4, 1.2])
    assert p.mean == pytest.approx(2.0) and p.n == 3
    assert p.se_spread == pytest.approx(1 / math.sqrt(3), rel=1e-14)
    assert p.se_block == pytest.approx(1.3 / 3, rel=1e-14)
    assert p.se == pytest.approx(1 / math.sqrt(3))
    # per bin, a NaN (bin empty in one run) leaves that run out of that bin only
    q = pool([[1.0, 5.0], [3.0, np.nan], [2.0, 7.0]], [[0.1, 0.1], [0.1, 0.1], [0.1, 2.0]])
    np.testing.assert_allclose(q.mean, [2.0, 6.0])
    np.testing.assert_array_equal(q.n, [3, 2])
    np.testing.assert_allclose(q.se_spread, [1 / math.sqrt(3), math.sqrt(2) / math.sqrt(2)])
    np.testing.assert_allclose(q.se_block, [math.sqrt(0.03) / 3, math.sqrt(4.01) / 2])
    assert np.isnan(pool([1.0], [0.1]).se_spread)
    with pytest.raises(ValueError, match="ses"):
        pool([1.0, 2.0], [0.1])
    # z with the larger SE of each side, or either SE alone
    a, b = Pooled(1.0, 0.3, 0.4, 3), Pooled(0.0, 0.3, 0.1, 3)
    assert z_score(a, b) == pytest.approx(1 / 0.5)
    assert z_score(a, b, "se_spread") == pytest.approx(1 / math.hypot(0.3, 0.3))
    assert z_score(a, b, "se_block") == pytest.approx(1 / math.hypot(0.4, 0.1))
    with pytest.raises(ValueError, match="which"):
        z_score(a, b, "sd")


def test_case_validation_names_the_field():
    c = ensemble.Case("softdem", 0.001, 70.0, 49979687, rules=31)
    assert c.rules == "liggghts" and c.ruleset == "softdem:liggghts"
    assert ensemble.Case("softdem", 0.001, 70.0, 49979687, rules="4").rules == "4"
    assert ensemble.Case("softdem", 0.001, 70.0, 49979687).rules == "softdem"
    assert c.key() != ensemble.Case("softdem", 0.001, 70.0, 49979687, rules=1).key()
    for kw, field in ((dict(code="lammps"), "Case.code"), (dict(rules=32), "rules"),
                      (dict(rules="both"), "rules"), (dict(duration=0.0), "Case.duration"),
                      (dict(transient=-1.0), "Case.transient"), (dict(base_block=1e-4), "base_block")):
        args = dict(code="softdem", amplitude=0.001, frequency=70.0, seed=49979687) | kw
        with pytest.raises(ValueError, match=field):
            ensemble.Case(**args)
    with pytest.raises(ValueError, match="Case.rules"):
        ensemble.Case("liggghts", 0.001, 70.0, 49979687, rules="softdem")


def test_bed_bins_hold_the_mass_fraction():
    # 100 spheres per bin in 10 bins: 99% lies below the top of bin 9 of 10 only when bin 10
    # holds < 1%: here the last bin holds 0.5 of a sphere -> it is not the bed
    n = np.array([100.0] * 9 + [0.5])
    inbed = ensemble._bed_bins(n, n)
    assert inbed[:9].all() and not inbed[9]
    assert ensemble._bed_bins(np.ones(4), np.ones(4)).all()


def test_case_estimates_of_a_stored_case_are_the_block_statistics(tmp_path):
    # a synthetic case: 500 samples of 40 spheres (random heights and velocities; 25 samples
    # per profile block): stored and read back, blocks of 4 profile blocks give 5 equal
    # blocks of 100 samples. The centre of mass's value is the series' mean and its error is
    # exactly std(block means) / sqrt(5) (the jackknife of a mean); the bed's Ek is the
    # observer's bulk Ek over all samples
    import softdem
    from studies.bed import PaperBed
    case = ensemble.Case("softdem", 0.001, 70.0, 49979687, transient=0.0, duration=0.985,
                         dump_every=197)
    bed = PaperBed(amplitude=0.001, frequency=70.0)
    prof, series = ensemble._observers(case, bed)
    rng = np.random.default_rng(4)
    n = 40
    for k in range(500):
        t = (k + 1) * 197e-5
        x = np.column_stack([rng.uniform(0, 0.08, n), rng.uniform(0, 0.08, n),
                             rng.uniform(0.0, 0.1 + 0.02 * np.sin(k / 30), n)])
        s = softdem.Sample(t=t, phase=(70 * t) % 1.0, floor_z=0.0, floor_v=0.0, x=x,
                           v=rng.normal(0, 0.05, (n, 3)), w=np.zeros((n, 3)),
                           m=np.full(n, 9.05e-4), r=np.full(n, 0.006), box=(0.08, 0.08, 1.0))
        prof.observe(s)
        series.observe(s)
    stem = ensemble.store_case(tmp_path / case.label(), case, prof, series, {})
    data = ensemble.load_case(stem)
    assert data.case == case and data.n_base == 20
    est = ensemble.case_estimates(data, 4)
    z = np.asarray(series.zcm)
    assert est["zcm"][0] == pytest.approx(z.mean(), rel=1e-13)
    assert est["zcm"][1] == pytest.approx(z.reshape(5, 100).mean(axis=1).std(ddof=1) / math.sqrt(5),
                                          rel=1e-10)
    assert est["Ek"][0] == pytest.approx(prof.bulk()["Ek"], rel=1e-13)
    assert est["Ek(z)"][0].shape == (bed.edges().size - 1,)
    np.testing.assert_allclose(np.nansum(est["n(z)"][0]), n, rtol=1e-12)

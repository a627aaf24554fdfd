"""The event-driven references of the kinetic check and the comparison machinery.

Default tests use the stored tables (studies/data/kinetic_check) and synthetic data; the
physics assertion of the new closure set runs once that set exists; the ``slow`` test reruns
one small event-driven case with another seed.
"""
from types import SimpleNamespace

import functools

import numpy as np
import pandas as pd
import pytest

from studies import kinetic_check as kc
from studies.fields import ProfileObserver

SUMMARY = kc.DEFAULT_DIR / "summary.csv"
needs_tables = pytest.mark.skipif(not SUMMARY.exists(), reason="no stored reference tables")


def _stored():
    return pd.read_csv(SUMMARY)


# ------------------------------------------------------------------ input validation
def test_bad_case_and_options_raise_naming_the_field():
    with pytest.raises(ValueError, match="Case.restitution"):
        kc.Case(1.5, 1)
    with pytest.raises(ValueError, match="Case.layers"):
        kc.Case(0.9, 0)
    with pytest.raises(ValueError, match="Case.engine"):
        kc.Case(0.9, 1, engine="lammps")
    with pytest.raises(ValueError, match="Case.tangential_restitution"):
        kc.Case(0.9, 1, friction=0.9, tangential_restitution=1.5)
    with pytest.raises(ValueError, match="min_duration"):
        kc.measure(kc.Case(0.9, 1), min_duration=-1.0)


def test_case_depths_are_the_issue_s_sphere_numbers():
    # N = round(N_L Lx Ly / d^2) with 80 x 80 mm and d = 12 mm: 44.4 -> 44, 88.9 -> 89
    assert kc.Case(0.9, 1).n == 44 and kc.Case(0.9, 2).n == 89
    assert kc.Case(0.9, 4).n == 178 and kc.Case(0.9, 12).n == 533


# ------------------------------------------------------------------ statistics
def _synthetic_observer(sigma=(1.0, 1.0, np.sqrt(2.0)), n=400, samples=300, seed=3):
    rng = np.random.default_rng(seed)
    edges = np.linspace(0.0, 0.1, 11)
    obs = ProfileObserver(edges, 0.0064, n_phase=4, block_samples=10, n_blocks=10)
    for k in range(samples):
        x = np.column_stack([rng.uniform(0, 0.08, n), rng.uniform(0, 0.08, n),
                             rng.uniform(0.006, 0.094, n)])
        phase = (k % 4 + 0.5) / 4
        # a mean flow locked to the phase, which T and Tz remove
        v = rng.normal(size=(n, 3)) * np.asarray(sigma)
        v[:, 2] += np.sin(2 * np.pi * phase)
        obs.observe(SimpleNamespace(t=0.01 * k, phase=phase, x=x, v=v,
                                    m=np.full(n, 2.0), r=np.full(n, 0.006), dissipation=None,
                                    dissipation_edges=None))
    return obs


def test_moment_columns_reproduce_the_observer_and_the_anisotropy():
    # same moments, same small-sample correction: T equal to round-off; with variances
    # (1, 1, 2) per unit mass and m = 2, Tz = 4 and T = 8/3, so Tz/T = 1.5. 1.2e4 values per
    # bin: a variance has relative SE sqrt(2 / 1.2e4) = 1.3% (tolerance 4 of them, 5.2%, for
    # Tz); Tz/T has relative SE 0.8% (tolerance 3%)
    obs = _synthetic_observer()
    table = obs.table()
    mom = obs.state_dict()["blocks"].sum(axis=0)
    count, T, Tz = kc._moment_columns(mom)
    np.testing.assert_allclose(T, table["T"].to_numpy(), rtol=1e-12)
    np.testing.assert_allclose(count / obs.n_samples, table["n"].to_numpy(), rtol=1e-12)
    np.testing.assert_allclose(Tz / T, 1.5, rtol=0.03)
    np.testing.assert_allclose(Tz, 4.0, rtol=0.052)


def test_temperature_minimum_found_where_it_is_and_not_where_it_is_not():
    d = 0.012
    z = np.arange(0.006, 0.15, d / 4)
    rng = np.random.default_rng(0)
    se = np.full(z.size, 0.01)
    z0 = 0.07
    groups = 1.0 + 40.0 * (z - z0) ** 2 + rng.normal(0, se * np.sqrt(20), (20, z.size))
    T = groups.mean(axis=0)
    tm = kc.temperature_minimum(z, T, se, d, T_groups=groups)
    # the bootstrap SE of the vertex is the measure of its scatter: within 4 of them (and
    # within one bin, the resolution the brief asks for)
    assert tm["found"]
    assert abs(tm["z"] - z0) <= max(4 * tm["z_se"], d / 4)
    mono = 1.0 + 2.0 * (0.15 - z) + rng.normal(0, 0.01, z.size)
    assert not kc.temperature_minimum(z, mono, se, d)["found"]


# ------------------------------------------------------------------ the comparison machinery
@needs_tables
def test_the_reference_against_itself_has_zero_error():
    # the 'kinetic' profile is ED's own (heights shifted to the kinetic floor z = 0):
    # linear interpolation at its own nodes is exact, so both errors vanish to round-off
    for name in _stored()["case"]:
        prof, groups, s = kc.load(name)
        ok = np.isfinite(prof["T"]) & np.isfinite(prof["n"])
        r = kc.reference_bed(kc.Case(s["e"], s["layers"])).radius
        kin = pd.DataFrame({"z": prof["z"][ok] - r, "n": prof["n"][ok], "T": prof["T"][ok]})
        out = kc.profile_errors(prof, kin, r, groups)
        assert out["err_T"] < 1e-12 and out["err_n"] < 1e-12, name


@needs_tables
def test_linear_se_of_the_l2_error_matches_a_parametric_bootstrap():
    # linear propagation of independent per-bin errors against B = 4000 redraws of the
    # reference within them: the bootstrap's SD has relative sampling error 1/sqrt(2 (B-1))
    # = 1.1%; the second-order term is of order se/q ~ 1%: tolerance 6%
    import kinetic
    name = _stored()["case"].iloc[0]
    prof, _, s = kc.load(name)
    bed = kc.reference_bed(kc.Case(s["e"], s["layers"]))
    kin = kinetic.solve(**bed.kinetic_inputs(), closure="lun")
    n = prof["n"].to_numpy()
    mask = n > kc.MASK_FRACTION * n.max()
    nk, Tk = kc._kinetic_on(prof["z"].to_numpy()[mask], kin, bed.radius)
    rng = np.random.default_rng(7)
    for q, qk in (("T", Tk), ("n", nk)):
        p, se = prof[q].to_numpy()[mask], prof[q + "_se"].to_numpy()[mask]
        err, err_se = kc.l2_error(p, qk, se)
        boot = [kc.l2_error(p + se * rng.normal(size=p.size), qk)[0] for _ in range(4000)]
        assert err_se == pytest.approx(np.std(boot, ddof=1), rel=0.06), q


@needs_tables
def test_stored_tables_meet_the_brief():
    # the reference rules: TC rule below 2% elastic in the asserted cases (the others report
    # it), transient >= 2 s, >= 10 groups each of >= 5 autocorrelation times of the bed's
    # energy, every centre inside the binned range, and the steady state: the floor's power
    # equals the dissipation within 4 combined SE
    s = _stored()
    assert (s.loc[s["asserted"], "tc_fraction"] < 0.02).all()
    assert (s["transient"] >= 2.0).all()
    assert (s["n_groups"] >= 10).all() and (s["groups_over_tau"] >= 5 * 0.999).all()
    np.testing.assert_allclose(s["centres_in_table"], s["N"], rtol=1e-3)
    gap = (s["floor_power"] - s["dissipation"]).abs()
    assert (gap <= 4 * np.hypot(s["floor_power_se"], s["dissipation_se"])).all()
    assert (s["ledger_residual_rel"].abs() < 1e-9).all()


@needs_tables
def test_compare_runs_every_closure_and_reports_outcomes():
    t = kc.compare("dense", n_boot=20)
    assert len(t) == len(_stored())
    assert {"err_T", "err_n", "err_T_se", "floor_ratio", "status"} <= set(t.columns)
    conv = t["status"] == "CONVERGED"
    assert (t.loc[conv, "err_T"] > 0).all() and np.isfinite(t.loc[conv, "err_T_se"]).all()
    with pytest.raises(ValueError, match="closure"):
        kc.compare("no_such_closure")


# ------------------------------------------------------------------ issue 15's physics
def _has_closure(name):
    import kinetic
    try:
        kinetic.get_closure(name)
    except ValueError:
        return False
    return True


# issue 15 asks, at e in {0.95, 0.9, 0.8} and 1-2 layers, T within 10% and n within 15%. The
# short version of tests/kinetic/test_kinetic_vs_ed.py (slow, which also tests "better than
# lun" and records every miss): the published set meets it where the bed's top is not a
# Knudsen gas heated by the Navier-Stokes mu term; the set with mu weighted by the exobase
# factor everywhere but at e 0.8 / 2 layers (anisotropic bulk, wall contact layer); the
# two-temperature set everywhere but at e 0.8 (1 layer: T in the rarefied top; 2 layers: n
# in the floor's contact layer).
ISSUE_15 = {
    "garzo_dufty": {"e0.95_L1": None, "e0.95_L2": None, "e0.90_L2": None,
                    "e0.90_L1": "T 0.141: the Navier-Stokes mu heats the rarefied top",
                    "e0.80_L1": "T 0.348: the Navier-Stokes mu heats the rarefied top",
                    "e0.80_L2": "T 0.240: rarefied top, anisotropic bulk, wall layer"},
    "garzo_dufty_knudsen": {"e0.95_L1": None, "e0.95_L2": None, "e0.90_L1": None,
                            "e0.90_L2": None, "e0.80_L1": None,
                            "e0.80_L2": "T 0.203, n 0.182: bulk anisotropy (ED T_z/T 1.15-1.2), "
                                        "the hard-wall contact layer at the floor"},
    "garzo_dufty_anisotropic": {"e0.95_L1": None, "e0.95_L2": None, "e0.90_L1": None,
                                "e0.90_L2": None,
                                "e0.80_L1": "T 0.131: the weighted mu lifts T in the "
                                            "rarefied top (ED isothermal there)",
                                "e0.80_L2": "n 0.189: ED's hard-wall contact layer at the "
                                            "floor"},
}


@functools.lru_cache(maxsize=None)
def _issue_15_errors(closure):
    return kc.compare(closure, n_boot=20).set_index("case")


@needs_tables
@pytest.mark.parametrize("closure, case, miss", [
    pytest.param(cl, case, miss, marks=[pytest.mark.xfail(strict=True, reason=miss)] if miss else [],
                 id=f"{cl}-{case}")
    for cl, cases in ISSUE_15.items() for case, miss in cases.items()])
def test_issue_15_tolerances(closure, case, miss):
    if not _has_closure(closure):
        pytest.skip(f"kinetic has no closure {closure!r}")
    r = _issue_15_errors(closure).loc[case]
    assert r["status"] == "CONVERGED"
    # the tolerances are the issue's; the errors' bootstrap SE is 0.001-0.006
    assert r["err_T"] <= 0.10 and r["err_n"] <= 0.15, (r["err_T"], r["err_n"])


# issue 15: where ED shows a temperature minimum (e0.95 L2 at 10.1 +- 0.8 cm, e0.80 L2 at
# 5.3 +- 0.3 cm among the asserted cases), the theory's within one diameter of it
T_MINIMUM = {"garzo_dufty_anisotropic": {
    "e0.80_L2": None,
    "e0.95_L2": "8.4 cm against ED's 10.1 cm (1.43 d): the mu-driven rise above the minimum "
                "starts too low in the rarefied top"}}


@needs_tables
@pytest.mark.parametrize("closure, case, miss", [
    pytest.param(cl, case, miss, marks=[pytest.mark.xfail(strict=True, reason=miss)] if miss else [],
                 id=f"{cl}-{case}")
    for cl, cases in T_MINIMUM.items() for case, miss in cases.items()])
def test_issue_15_temperature_minimum(closure, case, miss):
    if not _has_closure(closure):
        pytest.skip(f"kinetic has no closure {closure!r}")
    r = _issue_15_errors(closure).loc[case]
    assert np.isfinite(r["z_Tmin_ed"]), "ED has a minimum in this case"
    assert r["dz_Tmin_d"] <= 1.0, (r["z_Tmin_kin"], r["z_Tmin_ed"])


# ------------------------------------------------------------------ reproducibility
@pytest.mark.slow
@needs_tables
def test_an_independent_run_reproduces_the_stored_table(tmp_path):
    # e = 0.8, 2 layers, seed 1 against the stored seed 0: independent realisations, so bed T
    # and floor power agree within 3 combined SE, and the T and n profiles within 2 combined
    # SE in at least 80% of the compared bins (95% expected for independent bins)
    name = "e0.80_L2"
    prof0, _, s0 = kc.load(name)
    t = kc.run([name], tmp_path, seed=1, min_duration=20.0, verbose=False)
    prof1, _, s1 = kc.load(name, tmp_path)
    s1 = t.iloc[0]
    for key in ("T_bed", "floor_power"):
        assert abs(s1[key] - s0[key]) <= 3 * np.hypot(s1[key + "_se"], s0[key + "_se"]), key
    nb = min(len(prof0), len(prof1))
    p0, p1 = prof0.iloc[:nb], prof1.iloc[:nb]
    mask = (p0["n"] > kc.MASK_FRACTION * p0["n"].max()).to_numpy()
    for q in ("T", "n"):
        dev = np.abs(p1[q] - p0[q]).to_numpy()[mask]
        se = np.hypot(p1[q + "_se"], p0[q + "_se"]).to_numpy()[mask]
        assert np.mean(dev <= 2 * se) >= 0.8, q

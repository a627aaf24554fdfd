"""The kinetic boundary-value solver: conservation, cut-off independence, the few-layer
limit, A f invariance, the paper's bed (plug), named outcomes and bad input."""

import math

import numpy as np
import pytest
from scipy.integrate import simpson

import kinetic
from kinetic import Status

D, M = 0.012, 9.048e-4
PAPER = dict(N=1440, Lx=0.08, Ly=0.08, d=D, m=M, e=0.25)
# a fluidised bed: two layers' worth of fairly elastic grains (Lun et al. closures)
FLUID = dict(N_A=2.0 / D ** 2, d=D, m=M, e=0.9, A=1e-3, f=50.0, closure="lun")


@pytest.fixture(scope="module")
def fluid():
    return kinetic.solve(**FLUID)


def _fine(df, n=20001):
    """The profile on a fine grid, uniform in s = -ln(1 - x), from the collocation spline."""
    S = df.attrs["solution"].s[-1]
    return kinetic.profile_at(df, -np.expm1(-np.linspace(0.0, S, n)))


def test_fluid_case_converges(fluid):
    a = fluid.attrs
    assert a["status"] is Status.CONVERGED and a["success"] and a["plug"] is None
    assert list(fluid.columns) == kinetic.COLUMNS
    assert np.all(fluid["T"] > 0) and np.all(np.diff(fluid["z"]) > 0)
    assert np.all(np.diff(fluid["T"]) < 0)  # T falls with height (paper section 3.2)
    assert a["eta_max"] < 0.64


@pytest.mark.parametrize("case", ["fluid", "plug"])
def test_conservation_after_solving(case, fluid):
    # Integrated independently of the package's own checks: Simpson in z over the
    # collocation spline sampled finely (uniform in s = -ln(1 - x), 20001 points).
    # tol = 1e-6 leaves both within 1e-6 relative, for a fluid bed and for the paper's plug.
    df = fluid if case == "fluid" else kinetic.solve(**PAPER, A=1e-3, f=100.0,
                                                       closure="dense")
    p = _fine(df)
    a = df.attrs
    NA, delta = a["inputs"]["N_A"], a["options"]["delta"]
    assert a["residuals"]["energy"] < 1e-6 and a["residuals"]["mass"] < 1e-6
    diss = simpson(p["gamma"].to_numpy(), x=p["z"].to_numpy())
    assert diss == pytest.approx(a["J_bottom"], rel=1e-6)
    # particles above the cut x = 1 - delta: delta N_A (= P(cut) / (m g))
    mass = simpson(p["n"].to_numpy(), x=p["z"].to_numpy()) + delta * NA
    assert mass == pytest.approx(NA, rel=1e-6)
    # hydrostatics: P(0) = m g N_A
    assert p["P"].iloc[0] == pytest.approx(M * 9.81 * NA, rel=1e-14)


def test_top_cutoff_independence():
    # The free top is a regular point in s: the cut at x = 1 - delta changes the profile by
    # O(delta^2) in J; compared at the same x on [0, 1 - 1e-4], beyond solver noise
    # (tol = 1e-8 so that discretisation stays below 1e-7) nothing may move by 1e-6.
    x = np.linspace(0.0, 1 - 1e-4, 301)
    prof = {dl: kinetic.profile_at(kinetic.solve(**FLUID, delta=dl, tol=1e-8), x)
            for dl in (1e-4, 1e-5, 1e-6)}
    ref = prof[1e-6]
    for dl in (1e-4, 1e-5):
        p = prof[dl]
        assert np.max(np.abs(p["T"] / ref["T"] - 1)) < 1e-6
        assert np.max(np.abs(p["eta"] / ref["eta"] - 1)) < 1e-6
        assert np.max(np.abs(p["J"] - ref["J"])) < 1e-6 * ref["J"].iloc[0]
        assert np.max(np.abs(p["z"] - ref["z"])) < 1e-6 * ref["z"].iloc[-1]


@pytest.mark.validate
def test_few_layer_nearly_elastic_limit():
    # As N_A d^2 -> 0 (dilute closures, Lun dissipation, small-amplitude floor) the bed is
    # isothermal at T* = 2 sqrt(2) m <V^2> / (pi (1 - e^2) N_A d^2), with a barometric eta.
    # Derivation: floor input sqrt(2/pi) m g N_A 2<V^2>/sqrt(T/m) = total dilute dissipation
    # over the barometric profile, integral of 2 sqrt(pi)(1-e^2) n^2 d^2 T^1.5/sqrt(m) dz =
    # sqrt(pi)(1-e^2) d^2 N_A^2 g sqrt(m T).  The formula is right as stated.  The
    # deviation comes from conduction across the layer: relative (1 - e^2)(N_A d^2)^2 times
    # O(1), so it falls ~25-fold per five-fold step in depth.
    e, A, f, g = 0.9, 1e-3, 50.0, 9.81
    V2 = 0.5 * (2 * math.pi * A * f) ** 2
    devT, devn = [], []
    for depth in (0.5, 0.1, 0.02):
        NA = depth / D ** 2
        df = kinetic.solve(N_A=NA, d=D, m=M, e=e, A=A, f=f, closure="dilute")
        assert df.attrs["status"] is Status.CONVERGED
        Tlim = 2 * math.sqrt(2) * M * V2 / (math.pi * (1 - e ** 2) * depth)
        ell = Tlim / (M * g)
        z, n = df["z"].to_numpy(), df["n"].to_numpy()
        low = z < 5 * ell  # where 99.3% of the particles are
        devT.append(np.max(np.abs(df["T"] / Tlim - 1)))
        devn.append(np.max(np.abs(n[low] / (NA / ell * np.exp(-z[low] / ell)) - 1)))
    assert devT[-1] < 1e-4 and devn[-1] < 1e-3
    for dev in (devT, devn):
        assert dev[0] > 10 * dev[1] > 100 * dev[2]  # steadily, about (N_A d^2)^2


def test_af_invariance():
    # A and f enter only through the floor velocity A omega (paper section 3.2)
    a = kinetic.solve(**{**FLUID, "A": 1e-3, "f": 50.0})
    b = kinetic.solve(**{**FLUID, "A": 2.5e-3, "f": 20.0})
    for col in ("z", "T", "eta", "J", "gamma"):
        np.testing.assert_allclose(a[col], b[col], rtol=1e-9)


@pytest.mark.validate
@pytest.mark.parametrize("f", [10.0, 20.0, 70.0, 100.0])
def test_paper_bed_paper_closures_is_a_plug(f):
    # The literal model (CS g0, (1-e), e = 0.25, N_A d^2 = 32.4): a thin agitated layer at
    # the floor under a frozen plug whose eta runs past any sphere packing (0.7405) toward
    # CS's limit 1, with T collapsing by ~15 orders of magnitude.  Named outcome, diagnosed.
    df = kinetic.solve(**PAPER, A=1e-3, f=f, closure="paper")
    a = df.attrs
    assert a["status"] is Status.PLUG and not a["success"]
    p = a["plug"]
    assert p["eta_max"] > 0.99 and p["T_ratio"] < 1e-10 and p["frozen_fraction"] > 0.5
    assert 0 < p["z_collapse"] < 0.1  # within a few diameters of the floor
    assert "plug" in a["message"] and "z =" in a["message"]
    # the model's plug is itself a converged solution, conserving energy and mass
    assert a["converged"] and a["residuals"]["energy"] < 1e-6 and a["residuals"]["mass"] < 1e-6
    with pytest.raises(kinetic.PlugError, match="plug"):
        kinetic.raise_for_status(df)


@pytest.mark.parametrize("closure", ["dense", "lun"])
def test_paper_bed_dense_closures(closure):
    # A g0 diverging at random close packing bounds eta below 0.64 and solve_bvp converges
    # (reported: converged profile, conservation to 1e-6).  But the plug is physics, not a
    # CS artefact: where eta is near its limit at fixed pressure, g0 ~ P/T, so k ~ 1/sqrt(T)
    # and balancing d/dz(k dT/dz) = gamma gives T ~ exp(-z/l) with
    # l = d sqrt(M / (12 (1 - e))) = 0.46 d ((1 - e), M = 1 + 9 pi/32) or
    # d sqrt(M / (6 (1 - e^2))) = 0.58 d (Lun), independent of g0.  Over the ~26 d of the
    # bed T falls by ~e^-50, and the result is diagnosed as a plug at eta -> eta_c.
    for f in (10.0, 100.0):
        df = kinetic.solve(**PAPER, A=1e-3, f=f, closure=closure)
        a = df.attrs
        assert a["converged"] and a["nodes"] > 0
        assert a["residuals"]["energy"] < 1e-6 and a["residuals"]["mass"] < 1e-6
        assert a["eta_max"] < 0.64 and a["eta_min"] > 0.4
        assert a["status"] is Status.PLUG and a["plug"]["T_ratio"] < 1e-10
        assert np.all(np.diff(df["T"]) <= 0)
        # the measured e-folding length against the dense-limit l (within 10%: the plug's
        # lower part is not yet at the limit G -> infinity that l assumes)
        Mlim, e = 1 + 9 * math.pi / 32, PAPER["e"]
        ell = D * math.sqrt(Mlim / (12 * (1 - e)) if closure == "dense"
                            else Mlim / (6 * (1 - e * e)))
        assert a["plug"]["decay_length"] == pytest.approx(ell, rel=0.1)


def test_dense_closure_fluid_bed_converges():
    df = kinetic.solve(**{**FLUID, "closure": "dense"})
    assert df.attrs["status"] is Status.CONVERGED
    assert df.attrs["eta_max"] < 0.64


def test_no_steady_state_elastic():
    df = kinetic.solve(**{**FLUID, "e": 1.0, "e_w": 1.0})
    assert df.attrs["status"] is Status.NO_STEADY_STATE and len(df) == 0
    assert "nothing dissipates" in df.attrs["message"]
    with pytest.raises(kinetic.NoSteadyStateError):
        kinetic.solve(**{**FLUID, "e": 1.0}, strict=True)
    rest = kinetic.solve(**{**FLUID, "A": 0.0})
    assert rest.attrs["status"] is Status.NO_STEADY_STATE


def test_elastic_grains_inelastic_floor_isothermal():
    # e = 1, e_w < 1: only the floor exchanges energy; steady state where its flux vanishes:
    # 2(1+e_w)<V^2> = (1-e_w^2)(T/m + 1.5<V^2>) (small-amplitude form) -> isothermal T*.
    ew = 0.8
    df = kinetic.solve(N_A=0.5 / D ** 2, d=D, m=M, e=1.0, e_w=ew, A=1e-3, f=50.0,
                       closure="dilute")
    assert df.attrs["status"] is Status.CONVERGED
    V2 = 0.5 * (2 * math.pi * 1e-3 * 50.0) ** 2
    Tstar = M * (2 * V2 / (1 - ew) - 1.5 * V2)
    np.testing.assert_allclose(df["T"], Tstar, rtol=1e-6)


def test_solver_failure_is_named():
    df = kinetic.solve(**FLUID, max_nodes=12)
    a = df.attrs
    assert a["status"] is Status.MAX_NODES and not a["success"]
    assert "max_nodes" in a["message"]
    with pytest.raises(kinetic.SolverError, match="max_nodes"):
        kinetic.raise_for_status(df)


def test_guess_reuse(fluid):
    again = kinetic.solve(**{**FLUID, "A": 1.05e-3}, guess=fluid)
    assert again.attrs["status"] is Status.CONVERGED
    assert again.attrs["solver_info"]["guess"] == "previous solution"
    assert again.attrs["T_floor"] > fluid.attrs["T_floor"]


@pytest.mark.parametrize("bed", [FLUID, {**PAPER, "A": 1e-3, "f": 100.0,
                                         "closure": "garzo_dufty_anisotropic"}],
                         ids=["lun-fluid", "anisotropic-plug"])
def test_restart_from_own_solution_needs_no_refinement(bed):
    """The residual-based restart mesh: the collocation residual falls like h^4, so on the
    mesh that asks for half the tolerance the same bed converges in one solve_bvp iteration
    (no node added), with no more nodes than the bisection-refined first solve, and the
    profile agrees with the first solve to the discretisation error (tol = 1e-6, checked
    at 1e-5 on a common grid)."""
    first = kinetic.solve(**bed)
    again = kinetic.solve(**bed, guess=first)
    info = again.attrs["solver_info"]
    assert info["guess"] == "previous solution" and info["bvp_iterations"] == 1
    assert np.max(again.attrs["solution"].rms) <= 1e-6
    assert again.attrs["nodes"] <= first.attrs["nodes"]
    x = np.linspace(0, 0.999, 200)
    np.testing.assert_allclose(kinetic.profile_at(again, x)["T"],
                               kinetic.profile_at(first, x)["T"], rtol=1e-5)


def test_collocation_residual_falls_like_h_cubed():
    """The law the restart mesh is built on: solve_bvp's rms residual (of the derivative
    of its fourth-order cubic) falls like h^3, so halving every interval of a converged
    mesh divides it by 8 (median log2 ratio 3 within 0.1 over intervals above 1e-8)."""
    from scipy.interpolate import CubicHermiteSpline
    from kinetic.solver import _bvp
    from kinetic.model import make_model
    first = kinetic.solve(**FLUID)
    sol = first.attrs["solution"]
    model, opts = make_model(sol.bed, sol.closure), kinetic.Options()
    spl = CubicHermiteSpline(sol.s, sol.y, sol.yp, axis=1)
    half = np.sort(np.concatenate((sol.s, 0.5 * (sol.s[1:] + sol.s[:-1]))))
    coarse, fine = _bvp(model, sol.s, spl(sol.s), opts), _bvp(model, half, spl(half), opts)
    assert len(coarse.x) == len(sol.s) and len(fine.x) == len(half)  # no node added
    r1, r2 = coarse.rms_residuals, fine.rms_residuals.reshape(-1, 2).max(axis=1)
    sel = r1 > 1e-8
    assert np.median(np.log2(r1[sel] / r2[sel])) == pytest.approx(3.0, abs=0.1)


def test_sweep_predictor_is_second_order():
    """The sweep's secant predictor in ln(A f): its miss of the next solution falls like
    step^2 (ratio 4 when the step halves, within 0.5 for the O(step) correction), where the
    previous solution alone misses by O(step) (ratio 2)."""
    from scipy.interpolate import CubicHermiteSpline
    from kinetic.sweep import _predict

    def misses(step):
        A = 1e-3 * np.exp(np.array([0.0, step, 2.0 * step]))
        sols = [kinetic.solve(**{**FLUID, "A": a}).attrs["solution"] for a in A]
        p = np.log(A * FLUID["f"])
        guess = _predict([(p[0], sols[0]), (p[1], sols[1])], p[2])
        true = CubicHermiteSpline(sols[2].s, sols[2].y, sols[2].yp, axis=1)(guess.s)
        return (np.max(np.abs(guess.y[0] - true[0])),
                np.max(np.abs(sols[1].y[0] - true[0])))

    (p1, c1), (p2, c2) = misses(0.1), misses(0.05)
    assert p1 / p2 == pytest.approx(4.0, abs=0.5)
    assert c1 / c2 == pytest.approx(2.0, abs=0.25)
    assert p2 < 0.05 * c2


def test_sweep_continues_without_refinement_rounds():
    """Along a continuation in A f (steps of 8%) each case starts from the secant predictor
    on the residual mesh of its neighbour: one solve_bvp iteration per case (two allowed,
    when a few intervals exceed tol), where a fresh mesh needs four refinement rounds for
    the plug bed."""
    out = kinetic.sweep(np.geomspace(0.8e-3, 1.6e-3, 10), 100.0, **PAPER,
                        closure="garzo_dufty_anisotropic")
    assert list(out.attrs["summary"]["status"]) == ["PLUG"] * 10
    its = [p.attrs["solver_info"]["bvp_iterations"] for p in out.attrs["profiles"][1:]]
    assert max(its) <= 2 and its.count(1) >= len(its) - 1


def test_sweep():
    A = np.array([1e-3, 2e-3, 1e-3, 0.5e-3])
    f = np.array([50.0, 25.0, 60.0, 100.0])
    out = kinetic.sweep(A, f, **{k: v for k, v in FLUID.items() if k not in ("A", "f")})
    summ = out.attrs["summary"]
    assert len(summ) == 4 and set(out["case"]) == {0, 1, 2, 3}
    assert list(summ["status"]) == ["CONVERGED"] * 4
    # (1 mm, 50 Hz), (2 mm, 25 Hz), (0.5 mm, 100 Hz) share one A f: one solve
    assert (summ["shared_with"] >= 0).sum() == 2
    assert summ.loc[2, "T_floor"] > summ.loc[0, "T_floor"]
    one = kinetic.solve(**{**FLUID, "A": 1e-3, "f": 60.0})
    # a different mesh (continued from the previous drive): agreement to discretisation
    # error, about tol = 1e-6, checked at 1e-5 on a common grid
    x = np.linspace(0, 0.999, 200)
    np.testing.assert_allclose(kinetic.profile_at(out.attrs["profiles"][2], x)["T"],
                               kinetic.profile_at(one, x)["T"], rtol=1e-5)
    assert out[out.case == 2]["T"].iloc[0] == pytest.approx(one["T"].iloc[0], rel=1e-5)


@pytest.mark.parametrize("field, value, match", [
    ("d", 0.0, "d=0.0 must be > 0"), ("d", -1.0, "d="), ("m", 0.0, "m="),
    ("N", 0, "N="), ("N", -5, "N="), ("N_A", -1.0, "N_A="),
    ("e", 1.5, r"e=1.5 must lie in \[0, 1\]"), ("e", -0.1, "e="),
    ("e_w", 2.0, "e_w="), ("A", -1e-3, "A=.* >= 0"), ("f", -1.0, "f=.* >= 0"),
    ("d", float("nan"), "d="), ("g", 0.0, "g="),
])
def test_bad_input(field, value, match):
    kw = dict(N=1440, Lx=0.08, Ly=0.08, d=D, m=M, e=0.25, A=1e-3, f=50.0)
    if field == "N_A":
        kw.pop("N"); kw.pop("Lx"); kw.pop("Ly")
    kw[field] = value
    with pytest.raises(ValueError, match=match):
        kinetic.solve(**kw)


def test_bad_input_other():
    with pytest.raises(ValueError, match="N_A"):
        kinetic.solve(d=D, m=M, e=0.5, A=1e-3, f=10.0)
    with pytest.raises(ValueError, match="Lx"):
        kinetic.solve(N=100, d=D, m=M, e=0.5, A=1e-3, f=10.0)
    with pytest.raises(ValueError, match="closure"):
        kinetic.solve(**FLUID | {"closure": "nope"})
    with pytest.raises(ValueError, match="delta"):
        kinetic.solve(**FLUID, delta=0.5)
    with pytest.raises(ValueError, match="f="):
        kinetic.sweep([1e-3, 1e-3], [10.0, -1.0], N_A=1e4, d=D, m=M, e=0.5)


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=6, deadline=None)
@given(depth=st.floats(0.05, 40.0), e=st.floats(0.0, 0.99), e_w=st.floats(0.3, 1.0),
       Af=st.floats(2e-4, 0.5), closure=st.sampled_from(["paper", "dense", "lun", "torquato"]))
def test_any_bed_gives_a_named_outcome(depth, e, e_w, Af, closure):
    # property: every physical input ends CONVERGED or PLUG (never a crash, never a silent
    # unconverged profile), and a converged one conserves energy and mass to 1e-6; eta may
    # equal eta_max only by rounding (eta_max expit(u) with 1 - expit(u) < 1e-16 in a plug).
    df = kinetic.solve(N_A=depth / D ** 2, d=D, m=M, e=e, e_w=e_w, A=Af / 50.0, f=50.0,
                       closure=closure)
    a = df.attrs
    assert a["status"] in (Status.CONVERGED, Status.PLUG)
    if a["converged"]:
        assert a["residuals"]["energy"] < 1e-6 and a["residuals"]["mass"] < 1e-6
        assert np.all(df["T"] > 0) and np.all(df["eta"] <= kinetic.get_closure(closure).eta_max)


def test_sweep_paper_bed_plug():
    out = kinetic.sweep(1e-3, [10.0, 20.0, 70.0, 100.0], **PAPER, closure="paper")
    summ = out.attrs["summary"]
    assert list(summ["status"]) == ["PLUG"] * 4
    assert np.all(np.diff(summ["T_floor"]) > 0)  # the floor layer heats with A f


@pytest.mark.parametrize("closure", ["lun", "paper", "torquato"])
def test_profile_satisfies_the_dimensional_equations(closure):
    # The solver works in its own dimensionless variables; here the solved profile is put
    # back into the dimensional equations written with the public closure functions.
    # Derivatives by centred differences on a fine grid: 1e-5 relative is their accuracy.
    kw = {**FLUID, "closure": closure, "tol": 1e-8}
    df = kinetic.solve(**kw)
    assert df.attrs["status"] is Status.CONVERGED
    cl = kinetic.get_closure(closure)
    p = kinetic.profile_at(df, -np.expm1(-np.linspace(0.0, 8.0, 40001)))
    z, n, T, P, J, gam = (p[c].to_numpy() for c in ("z", "n", "T", "P", "J", "gamma"))
    e, e_w = FLUID["e"], 1.0
    np.testing.assert_allclose(P, cl.pressure_of(n, T, D, e), rtol=1e-12)
    np.testing.assert_allclose(gam, cl.dissipation_of(n, T, D, M, e), rtol=1e-12)
    k = cl.conductivity_of(n, T, D, M)
    inner = slice(5, -5)
    dTdz = np.gradient(T, z)
    np.testing.assert_allclose(J[inner], (-k * dTdz)[inner], rtol=1e-5, atol=1e-5 * J[0])
    np.testing.assert_allclose(np.gradient(J, z)[inner], -gam[inner], rtol=1e-4,
                               atol=1e-5 * gam[0])
    np.testing.assert_allclose(np.gradient(P, z)[inner], (-M * 9.81 * n)[inner], rtol=1e-5)
    J0 = float(cl.floor_flux_of(P[0], T[0], M, FLUID["A"], FLUID["f"], e_w))
    assert J[0] == pytest.approx(J0, rel=1e-9)


def test_guess_from_another_closure_and_depth(fluid):
    # a guess from another closure set and depth is mapped (T(s) kept), not reused blindly
    other = kinetic.solve(**{**FLUID, "closure": "dense", "N_A": 3.0 / D ** 2}, guess=fluid)
    assert other.attrs["status"] is Status.CONVERGED
    direct = kinetic.solve(**{**FLUID, "closure": "dense", "N_A": 3.0 / D ** 2})
    assert other.attrs["T_floor"] == pytest.approx(direct.attrs["T_floor"], rel=1e-5)


# ---------------------------------------------------------------- garzo_dufty in the BVP

GD = {**FLUID, "closure": "garzo_dufty"}


@pytest.fixture(scope="module")
def gd_fluid():
    return kinetic.solve(**GD)


def test_gd_converges_and_splits_the_heat_flux(gd_fluid):
    a = gd_fluid.attrs
    assert a["status"] is Status.CONVERGED
    assert a["residuals"]["energy"] < 1e-6 and a["residuals"]["mass"] < 1e-6
    q, qT, qn = (gd_fluid[c].to_numpy() for c in ("q", "q_T", "q_n"))
    np.testing.assert_array_equal(q, gd_fluid["J"].to_numpy())
    np.testing.assert_allclose(qT + qn, q, rtol=1e-12, atol=1e-12 * q[0])
    # the dilute mu* > 0 (e < 1) with dn/dz < 0 carries heat upward where the bed is thin;
    # at the floor the Enskog mu* < 0 here (its collisional term e(e-1) < 0 wins at
    # eta ~ 0.2), so q_n changes sign once
    eta = gd_fluid["eta"].to_numpy()
    assert np.all(qn[eta < 0.02] > 0) and qn[0] < 0
    assert np.count_nonzero(np.diff(np.sign(qn[1:]))) == 1


@pytest.mark.parametrize("name", ["garzo_dufty", "garzo_dufty_knudsen"])
def test_gd_profile_satisfies_the_dimensional_equations(name):
    # q = -kappa dT/dz - mu dn/dz (mu with the exobase weight in the corrected set),
    # dq/dz = -gamma, dP/dz = -m g n with the public closure functions; centred differences
    # on the fine spline: 1e-5
    df = kinetic.solve(**{**GD, "closure": name}, tol=1e-8)
    cl = kinetic.get_closure(name)
    p = kinetic.profile_at(df, -np.expm1(-np.linspace(0.0, 8.0, 40001)))
    z, n, T, P, J, gam = (p[c].to_numpy() for c in ("z", "n", "T", "P", "J", "gamma"))
    e = GD["e"]
    np.testing.assert_allclose(P, cl.pressure_of(n, T, D, e), rtol=1e-12)
    np.testing.assert_allclose(gam, cl.dissipation_of(n, T, D, M, e), rtol=1e-12)
    k = cl.conductivity_of(n, T, D, M, e)
    mu = cl.mu_of(n, T, D, M, e, g=9.81)
    inner = slice(5, -5)
    flux = -k * np.gradient(T, z) - mu * np.gradient(n, z)
    np.testing.assert_allclose(J[inner], flux[inner], rtol=1e-5, atol=1e-5 * J[0])
    np.testing.assert_allclose(np.gradient(J, z)[inner], -gam[inner], rtol=1e-4,
                               atol=1e-5 * gam[0])
    np.testing.assert_allclose(p["q_n"].to_numpy()[inner], (-mu * np.gradient(n, z))[inner],
                               rtol=1e-5, atol=1e-5 * J[0])
    # the floor condition: the exact flux at the bulk's vertical temperature (1 + a) T(0)
    J0 = float(cl.floor_flux_of(P[0], T[0], M, GD["A"], GD["f"], 1.0, e=e))
    assert J[0] == pytest.approx(J0, rel=1e-9)
    assert df.attrs["floor_anisotropy"] == pytest.approx(cl.vertical_anisotropy(e), rel=1e-14)
    if cl.normal_stress:
        assert cl.vertical_anisotropy(e) == pytest.approx(
            1 + float(kinetic.garzo_dufty.normal_stress_coefficient(e)), rel=1e-14)


@pytest.mark.parametrize("name", ["garzo_dufty", "garzo_dufty_knudsen"])
def test_gd_top_cutoff_and_tol_independence(name):
    # the same checks as for the Fourier sets: the free top is regular in s (with the pure
    # Navier-Stokes mu T rises there like n^(-mu*/kappa*), z like e^(s c/(1-c)); the
    # exobase weight makes the top isothermal), so the cut moves nothing by 1e-6; tol
    # tightened 100-fold moves the profile by less than the looser tol
    x = np.linspace(0.0, 1 - 1e-4, 301)
    kw = {**GD, "closure": name}
    prof = {dl: kinetic.profile_at(kinetic.solve(**kw, delta=dl, tol=1e-8), x)
            for dl in (1e-4, 1e-6)}
    ref = prof[1e-6]
    p = prof[1e-4]
    for col in ("T", "eta"):
        assert np.max(np.abs(p[col] / ref[col] - 1)) < 1e-6
    assert np.max(np.abs(p["J"] - ref["J"])) < 1e-6 * ref["J"].iloc[0]
    loose = kinetic.profile_at(kinetic.solve(**kw, tol=1e-6), x)
    assert np.max(np.abs(loose["T"] / ref["T"] - 1)) < 1e-6


def test_gd_temperature_minimum():
    # with mu > 0 the temperature of a nearly elastic bed has a minimum above which it rises
    # (Brey & Ruiz-Montero 2004); Fourier's law alone (lun) cannot give one
    kw = dict(N_A=2.0 / D ** 2, d=D, m=M, e=0.95, A=1e-3, f=50.0)
    g = kinetic.solve(**kw, closure="garzo_dufty")
    T = g["T"].to_numpy()
    i = int(np.argmin(T))
    assert 0 < i < len(T) - 1 and T[-1] > T[i] * 1.01
    lun = kinetic.solve(**kw, closure="lun")["T"].to_numpy()
    assert np.all(np.diff(lun) <= 0)


# ---------------------------------------------------------------- defects of issue 15

@pytest.mark.parametrize("e, depth", [(0.5, 12.0), (0.1, 3.0)])
def test_dilute_overflow_cases_are_named(e, depth):
    # raised OverflowError from T0 ** 1.5 in _Model.bc before; the dilute set would need
    # eta >> 1 here (an ideal gas has no excluded volume): a quick NOT_APPLICABLE
    import time
    t0 = time.perf_counter()
    df = kinetic.solve(N_A=depth / D ** 2, d=D, m=M, e=e, A=1e-3, f=50.0, closure="dilute")
    assert time.perf_counter() - t0 < 1.0
    a = df.attrs
    assert a["status"] is Status.NOT_APPLICABLE and "does not apply" in a["message"]
    assert a["eta_floor_estimate"] > 1
    with pytest.raises(kinetic.SolverError, match="does not apply"):
        kinetic.raise_for_status(df)
    # the dense sets give a named outcome on the same beds
    for cl in ("lun", "garzo_dufty"):
        st = kinetic.solve(N_A=depth / D ** 2, d=D, m=M, e=e, A=1e-3, f=50.0,
                           closure=cl).attrs["status"]
        assert st in (Status.CONVERGED, Status.PLUG)


def test_bc_does_not_raise_on_overflowing_iterate():
    from kinetic.model import _Model
    bed = kinetic.Bed.from_inputs(N_A=12 / D ** 2, d=D, m=M, e=0.5, A=1e-3, f=50.0)
    for name in ("dilute", "lun", "garzo_dufty"):
        model = _Model(bed, kinetic.get_closure(name))
        with np.errstate(all="ignore"):
            r = model.bc(np.array([-745.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0]))
        assert r.shape == (3,)  # inf / nan residuals are solve_bvp's to reject, no exception


def test_fractional_particle_count_rejected():
    with pytest.raises(ValueError, match="N=1.5"):
        kinetic.solve(N=1.5, Lx=0.08, Ly=0.08, d=D, m=M, e=0.5, A=1e-3, f=50.0)


def test_huge_bed_no_warning_flood():
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        df = kinetic.solve(N_A=1e9, d=D, m=M, e=0.5, A=1e-3, f=50.0, closure="lun")
    assert df.attrs["status"] is Status.PLUG


@pytest.mark.parametrize("closure", sorted(kinetic.CLOSURE_SETS))
def test_deep_plug_table_is_finite(closure):
    """N_A d^2 = 1e9, e = 0.8: a plug where eps = 1 - eta/eta_max underflows to 1e-130 and
    g0 reaches 1e89; every column of the table is still a finite number (mu n/(k T) over
    d ln(eta Z)/d ln eta, both carrying eps, is of order one: no 0/0, no inf/inf)."""
    df = kinetic.solve(N_A=1e9 / D ** 2, d=D, m=M, e=0.8, A=1e-3, f=50.0, closure=closure)
    assert df.attrs["status"] is Status.PLUG
    bad = {c: int((~np.isfinite(df[c])).sum()) for c in df.columns}
    assert not any(bad.values()), bad


@pytest.mark.parametrize("closure", sorted(kinetic.CLOSURE_SETS))
def test_plug_where_eta_reaches_one_has_a_finite_flux(closure):
    """N_A d^2 = 1e10, e = 0.5 (paper set: Carnahan-Starling's g0 diverges at eta = 1, which
    the frozen plug reaches in floats): where T^(3/2) underflows the flux J and its parts are
    0 (not inf x 0 = NaN), and J stays within [0, J(0)] (it only falls with height: dJ/dz =
    -gamma <= 0) up to the integration's round-off, 1e-12 J(0)."""
    df = kinetic.solve(N_A=1e10 / D ** 2, d=D, m=M, e=0.5, A=1e-3, f=50.0, closure=closure)
    assert df.attrs["status"] is Status.PLUG
    bad = {c: int((~np.isfinite(df[c])).sum()) for c in df.columns}
    assert not any(bad.values()), bad
    J = df["J"].to_numpy()
    assert np.all(J >= -1e-12 * J[0]) and np.all(J <= J[0] * (1 + 1e-12))


def _aniso_laws(p, cl, e):
    """(P_zz, q law, q_n law, gamma) of the two-temperature set from the table's columns and
    public functions only: P_zz = n T_z + 2(1+e) eta g0 n T (3 + 2X)/5 (Grad-Enskog),
    q = -kappa_k X d[(3+2X)T/5]/dz - kappa_c dT/dz - mu dn/dz with garzo_dufty's kappa
    split into its terms in (1/g0, eta) and eta^2 g0, mu with the exobase weight at T_z."""
    z, n, T, Tz, eta = (p[c].to_numpy() for c in ("z", "n", "T", "T_z", "eta"))
    X = Tz / T
    g0 = cl.g0_of(eta)
    Pzz = n * Tz + 2 * (1 + e) * eta * g0 * n * T * (3 + 2 * X) / 5
    A0, A1, A2 = (float(a) for a in kinetic.garzo_dufty.kappa_coefficients(e))
    k0 = (75 / 64) / D ** 2 * np.sqrt(T / (np.pi * M))
    k_k, k_c = k0 * (A0 / g0 + A1 * eta), k0 * A2 * eta ** 2 * g0
    mu = cl.mu_of(n, T, D, M, e) * kinetic.closures.knudsen_factor(n, Tz, D, M, 9.81, g0)
    qn = -mu * np.gradient(n, z)
    q = -k_k * X * np.gradient((3 + 2 * X) * T / 5, z) - k_c * np.gradient(T, z) + qn
    return Pzz, q, qn, cl.dissipation_of(n, T, D, M, e)


@pytest.mark.parametrize("e", [0.8, 0.95])
def test_anisotropic_profile_satisfies_the_dimensional_equations(e):
    # the solved two-temperature bed in SI units against its laws written from public
    # functions (_aniso_laws): P = P_zz to round-off, dP/dz = -m g n, q and its q_n part,
    # dq/dz = -gamma and the floor's exact flux at the floor's own T_z; centred differences
    # on the fine spline (as for the one-temperature sets): 1e-5, 1e-4 on dq/dz
    name = "garzo_dufty_anisotropic"
    df = kinetic.solve(**{**FLUID, "e": e, "closure": name}, tol=1e-8)
    assert df.attrs["status"] is Status.CONVERGED
    cl = kinetic.get_closure(name)
    p = kinetic.profile_at(df, -np.expm1(-np.linspace(0.0, 8.0, 40001)))
    z, n, P, J, gam = (p[c].to_numpy() for c in ("z", "n", "P", "J", "gamma"))
    Pzz, q, qn, gam_law = _aniso_laws(p, cl, e)
    np.testing.assert_allclose(P, Pzz, rtol=1e-12)
    np.testing.assert_allclose(gam, gam_law, rtol=1e-12)
    inner = slice(5, -5)
    np.testing.assert_allclose(np.gradient(P, z)[inner], (-M * 9.81 * n)[inner], rtol=1e-5,
                               atol=1e-5 * M * 9.81 * n[0])
    np.testing.assert_allclose(J[inner], q[inner], rtol=1e-5, atol=1e-5 * J[0])
    np.testing.assert_allclose(p["q_n"].to_numpy()[inner], qn[inner], rtol=1e-5,
                               atol=1e-5 * J[0])
    np.testing.assert_allclose(np.gradient(J, z)[inner], -gam[inner], rtol=1e-4,
                               atol=1e-5 * gam[0])
    J0 = float(kinetic.closures.floor_flux_exact(P[0], p["T_z"].iloc[0], M, FLUID["A"],
                                                 FLUID["f"], 1.0))
    assert J[0] == pytest.approx(J0, rel=1e-9)


def test_anisotropic_top_cutoff_and_tol_independence():
    # as for the one-temperature sets: m3 = 0 at the cut is exact for a collisionless top
    # (every odd moment of its even f vanishes), so the cut moves nothing by 1e-6 (the
    # review measured 2e-7 for delta 1e-4); tol tightened 100-fold moves T and X by less
    # than the looser tol
    x = np.linspace(0.0, 1 - 1e-4, 301)
    kw = {**FLUID, "e": 0.8, "closure": "garzo_dufty_anisotropic"}
    prof = {dl: kinetic.profile_at(kinetic.solve(**kw, delta=dl, tol=1e-8), x)
            for dl in (1e-4, 1e-6)}
    ref, p = prof[1e-6], prof[1e-4]
    for col in ("T", "T_z", "eta"):
        assert np.max(np.abs(p[col] / ref[col] - 1)) < 1e-6, col
    assert np.max(np.abs(p["J"] - ref["J"])) < 1e-6 * ref["J"].iloc[0]
    loose = kinetic.profile_at(kinetic.solve(**kw, tol=1e-6), x)
    for col in ("T", "T_z"):
        assert np.max(np.abs(loose[col] / ref[col] - 1)) < 1e-6, col

"""The two-temperature bed (closure option ``anisotropy``, set ``garzo_dufty_anisotropic``):
its right-hand side against the isotropic model it extends, its local limit against Grad's
normal-stress excess, the moment laws it is built from re-evaluated independently, and the
solved bed's boundary conditions and elastic limit."""

import math
from dataclasses import replace

import numpy as np
import pytest

import kinetic
from kinetic import garzo_dufty as gd
from kinetic.closures import knudsen_factor
from kinetic.model import _AnisotropicModel, _Model, make_model

D, M = 0.012, 9.048e-4
ANISO = kinetic.get_closure("garzo_dufty_anisotropic")


def _bed(e=0.8, layers=2.0):
    return kinetic.Bed.from_inputs(N_A=layers / D ** 2, d=D, m=M, e=e, A=1e-3, f=50.0)


def _state(seed=0, n=40):
    rng = np.random.default_rng(seed)
    s = np.sort(rng.uniform(0.0, 12.0, n))
    u = rng.uniform(-8.0, 3.0, n)  # eta from 2e-4 to 0.61
    v = rng.uniform(-0.5, 2.0, n)
    X = rng.uniform(0.6, 2.5, n)
    Mm = rng.uniform(-1.0, 1.0, n)
    return s, u, v, X, Mm


def test_the_set_and_its_option():
    assert make_model(_bed(), ANISO).__class__ is _AnisotropicModel
    assert make_model(_bed(), kinetic.get_closure("garzo_dufty_knudsen")).__class__ is _Model
    assert ANISO.anisotropy and ANISO.knudsen and not ANISO.normal_stress
    with pytest.raises(ValueError, match="anisotropy"):
        replace(ANISO, anisotropy="yes")
    with pytest.raises(ValueError, match="floor_flux"):
        replace(ANISO, floor_flux="anisotropic")
    with pytest.raises(ValueError, match="normal_stress"):
        replace(ANISO, normal_stress=True)


@pytest.mark.parametrize("e", [0.5, 0.8, 0.95])
def test_isotropic_state_is_the_isotropic_model(e):
    """At X = 1, m3 = 0 the (u, v, zeta) equations are those of the one-temperature model
    without the normal stress, term for term (X enters only through T_z - T): equal to
    round-off."""
    bed = _bed(e)
    ma = make_model(bed, ANISO)
    mi = _Model(bed, replace(ANISO, anisotropy=False, normal_stress=False))
    s, u, v, _, _ = _state()
    y5 = np.vstack((u, v, np.zeros_like(s), np.ones_like(s), np.zeros_like(s)))
    ya, yi = ma.rhs(s, y5), mi.rhs(s, y5[:3])
    np.testing.assert_allclose(ya[:3], yi, rtol=1e-12, atol=1e-14)
    # and the floor condition: the exact flux at T_z = T
    ya0 = y5[:, 0].copy()
    ya0[0] = -1.0
    assert ma.floor_flux_y(ya0) == pytest.approx(mi.floor_flux_y(ya0[:3]), rel=1e-13)


@pytest.mark.parametrize("e", [0.5, 0.8, 0.95, 1.0])
def test_local_limit_is_grads_normal_stress(e):
    """Where m3 does not vary, d m3/dz = 0 means X = 1 + a with Grad's
    a = (4/5) zeta*/nu_eta* (garzo_dufty.normal_stress_coefficient): the source of M vanishes
    there, for every packing (both rates carry the same g0); relative 1e-12 (round-off)."""
    bed = _bed(e)
    ma = make_model(bed, ANISO)
    a = float(gd.normal_stress_coefficient(e))
    s, u, v, _, _ = _state(1)
    y = np.vstack((u, v, np.zeros_like(s), np.full_like(s, 1.0 + a), np.zeros_like(s)))
    dM = ma.rhs(s, y)[4]
    ghk = ma.local(s, u, y[3])[5]
    assert np.all(np.abs(dM) <= 1e-12 * np.maximum((8 / 15) * ghk, 1e-300))
    if e == 1.0:
        assert a == 0.0 and float(gd.nu_eta_star(1.0)) == 1.0  # elastic Chapman-Enskog


def _kappa_split(phi, chi, e):
    """(A0, A1, A2) of kappa* = A0/chi + A1 phi + A2 phi^2 chi from the public
    garzo_dufty.kappa_star alone: kappa* at three chi for the same phi (exact, a 3x3
    solve of the law's own form)."""
    chis = (1.0, 2.0, 4.0)
    A = np.array([[1.0 / c, phi, phi * phi * c] for c in chis])
    b = np.array([float(gd.kappa_star(phi, c, e)) for c in chis])
    return np.linalg.solve(A, b)


@pytest.mark.parametrize("e", [0.5, 0.8, 0.95, 1.0])
def test_moment_laws_independently(e):
    """The model's w, dX/ds, du/ds re-inserted into the laws it is built from, each written
    here in the model's units (d = m = g = 1) from public functions only (none of the model's
    kA0, kA1, kA2, cm, D): the equation of state
    P_zz = n T (X + 2(1+e) eta g0 (3 + 2X)/5) (Grad-Enskog), the heat flux
    q = -kappa_k X d[(3+2X)T/5]/dz - kappa_c dT/dz - mu dn/dz with kappa0 = (75/64) sqrt(T/pi),
    kappa = kappa0 kappa* (garzo_dufty.kappa_star), kappa_k its terms in 1/chi and phi,
    kappa_c its term in phi^2 chi, mu = (T kappa0/n) mu* (garzo_dufty.mu_star, chi's slope by
    central differences of g0_of) times the exobase weight at T_z = X T
    (closures.knudsen_factor); the third moment
    m3 = -(9/5)(n T X/nu_m)(kappa/kappa_kin) d[(X-1)T]/dz, kappa_kin = kappa0 A0/g0, with
    nu_m = (3/2) g0 nu_eta* nu0, nu0 = (16/5) n sqrt(pi T), and the relaxation
    nu_eta n T (X - 1).  Relative 1e-10 where only round-off separates the two evaluations;
    1e-7 on the heat flux (the slope of g0 by differences, step 1e-5: error ~1e-10 in
    d ln g0/d ln eta, times mu's share)."""
    bed = _bed(e)
    ma = make_model(bed, ANISO)
    cl = kinetic.get_closure(ANISO)
    assert cl.knudsen_limit == "collisionless" and cl.knudsen_weight == "exobase"
    s, u, v, X, Mm = _state(2)
    y = np.vstack((u, v, np.zeros_like(s), X, Mm))
    w, dX = ma._w_and_dX(y, ma._terms(s, y))
    du = ma.rhs(s, y)[0]
    eta = cl.eta_max / (1.0 + np.exp(-u))
    eps = 1.0 / (1.0 + np.exp(u))
    g = cl.g0_of(eta)
    n = 6 / math.pi * eta
    P = ma.Nh * np.exp(-s)
    h = P / n  # dz/ds = (pi/6) N e^(-s) / eta
    T = P / (n * (X + 2 * (1 + e) * eta * g * (3 + 2 * X) / 5))
    np.testing.assert_allclose(ma.local(s, u, X)[2], T, rtol=1e-12)
    dTdz, dXdz, dndz = -w * T / h, dX / h, n * eps * du / h
    k0 = 75 / 64 * np.sqrt(T / math.pi)
    A = np.array([_kappa_split(p, c, e) for p, c in zip(eta, g)])
    k_k = k0 * (A[:, 0] / g + A[:, 1] * eta)
    k_c = k0 * A[:, 2] * eta * eta * g
    k_kin = k0 * A[:, 0] / g
    step = 1e-5
    L = eta * (cl.g0_of(eta * (1 + step)) - cl.g0_of(eta * (1 - step))) / (2 * step * eta * g)
    mu = T * k0 / n * gd.mu_star(eta, g, L, e) * knudsen_factor(n, X * T, 1.0, 1.0, 1.0, g)
    kt = ma.local(s, u, X)[4]  # k / sqrt(T), only to undo the reduction of v and M
    q = v * kt * T ** 1.5 / h
    q_law = (-k_k * X * ((3 + 2 * X) / 5 * dTdz + 2 * T / 5 * dXdz) - k_c * dTdz - mu * dndz)
    np.testing.assert_allclose(kt * np.sqrt(T), k_k + k_c, rtol=1e-10)
    np.testing.assert_allclose(q, q_law, rtol=1e-7, atol=1e-9 * np.max(np.abs(q)))
    nu0 = 16 / 5 * n * np.sqrt(math.pi * T)
    nu_eta = g * float(gd.nu_eta_star(e)) * nu0
    m3 = Mm * kt * T ** 1.5 / h
    m3_law = (-(9 / 5) * n * T * X / (1.5 * nu_eta) * ((k_k + k_c) / k_kin)
              * ((X - 1) * dTdz + T * dXdz))
    np.testing.assert_allclose(m3, m3_law, rtol=1e-9, atol=1e-11 * np.max(np.abs(m3)))
    relax = ma._terms(s, y)[13] * kt * T ** 1.5 / h ** 2
    np.testing.assert_allclose(relax, nu_eta * n * T * (X - 1), rtol=1e-10,
                               atol=1e-300)


@pytest.fixture(scope="module")
def one_layer():
    bed = dict(N_A=1 / D ** 2, d=D, m=M, A=1e-3, f=50.0)
    return {e: kinetic.solve(**bed, e=e, closure=ANISO) for e in (0.8, 0.99, 0.999)}


def test_solved_bed_meets_its_boundary_conditions(one_layer):
    """Converged one-layer bed at e = 0.8: m3(0) = (4/5) q(0) (the floor keeps c_x, so
    Q_xxz(0) = 0) and m3 = 0 at the cut to the solver's bc_tol; the floor flux is evaluated
    at the floor's own T_z (attrs floor_anisotropy = T_z/T of the first row); T_x >= 0
    everywhere (the anisotropic Gaussian exists); the post-solve balances hold to
    check_tol."""
    df = one_layer[0.8]
    assert df.attrs["status"] is kinetic.Status.CONVERGED
    sol = df.attrs["solution"]
    y0, yS = sol.y[:, 0], sol.y[:, -1]
    assert y0[4] == pytest.approx(0.8 * y0[1], rel=1e-6)
    assert abs(yS[4]) <= 1e-6 * abs(y0[4])
    X = (df["T_z"] / df["T"]).to_numpy()
    assert df.attrs["floor_anisotropy"] == pytest.approx(X[0], rel=1e-12)
    assert np.all(X < 3.0) and np.all(X > 1.0)
    res = df.attrs["residuals"]
    assert res["energy"] < 1e-6 and res["mass"] < 1e-6


def test_anisotropy_vanishes_linearly_in_the_elastic_limit(one_layer):
    """All anisotropy is made by dissipation (Grad's a and the floor's power, which balances
    it, are both O(1 - e)): max(X - 1) falls tenfold from e = 0.99 to 0.999, within 10%
    (the O((1 - e)^2) part)."""
    dev = {e: float((one_layer[e]["T_z"] / one_layer[e]["T"] - 1).abs().max())
           for e in (0.99, 0.999)}
    assert dev[0.99] / dev[0.999] == pytest.approx(10.0, rel=0.1)


@pytest.mark.parametrize("wref", [1.0, 0.03])
def test_jacobian_matches_central_differences(wref):
    """rhs_jac (v and M columns analytic, u and X forward differences) against central
    differences of rhs in every column, in the solver's scaling: relative 1e-5 (the forward
    differences' O(sqrt(eps)) error on O(1) curvature)."""
    ma = make_model(_bed(0.8), ANISO)
    ma.wref = wref
    s, u, v, X, Mm = _state(3, n=12)
    y = np.vstack((u, v / wref, np.zeros_like(s), X, Mm / wref))
    jac = ma.rhs_jac(s, y)
    for j in range(5):
        step = 1e-6 * (1.0 + np.abs(y[j]))
        yp, ym = y.copy(), y.copy()
        yp[j] += step
        ym[j] -= step
        fd = (ma.rhs(s, yp) - ma.rhs(s, ym)) / (2 * step)
        scale = np.max(np.abs(fd), axis=1, keepdims=True) + 1e-300
        np.testing.assert_allclose(jac[:, j] / scale, fd / scale, atol=1e-5)


def test_guess_across_the_two_models_and_profile_at(one_layer):
    """A one-temperature solution starts the two-temperature solve and back (map_guess
    reads T with each model's own X), reaching the same profile as from scratch within
    1e-6 relative in T, compared through profile_at (each solution's own collocation
    spline, so no interpolation between the two meshes enters): two solves to the solver's
    tol 1e-6 differ by about that tol (tol 1e-6 against 1e-8 moves T by 1e-7 here);
    profile_at reproduces the table's floor row exactly (same spline)."""
    kw = dict(N_A=1 / D ** 2, d=D, m=M, A=1e-3, f=50.0, e=0.8)
    a = one_layer[0.8]
    b = kinetic.solve(**kw, closure="garzo_dufty_knudsen")
    c = kinetic.solve(**kw, closure=ANISO, guess=b)
    d = kinetic.solve(**kw, closure="garzo_dufty_knudsen", guess=a)
    x = np.linspace(0.0, 1.0 - 1e-6, 501)
    for ref, got in ((a, c), (b, d)):
        assert got.attrs["solver_info"]["guess"] == "previous solution"
        np.testing.assert_allclose(kinetic.profile_at(got, x)["T"],
                                   kinetic.profile_at(ref, x)["T"], rtol=1e-6)
    p = kinetic.profile_at(a, [0.0])
    assert p["T_z"].iloc[0] == pytest.approx(a["T_z"].iloc[0], rel=1e-12)


def test_beyond_the_gaussian_range_is_not_applicable():
    """e = 0.1, one layer: the floor layer reaches T_z/T >= 3 (T_x = (3 - X) T/2 < 0), which
    no Gaussian can have; the result is NOT_APPLICABLE, not success, and its message says
    where and how large (the table is kept to look at); an e = 0.8 bed inside the range stays
    CONVERGED with no such note."""
    df = kinetic.solve(N_A=1 / D ** 2, d=D, m=M, e=0.1, A=1e-3, f=50.0, closure=ANISO)
    X = (df["T_z"] / df["T"]).to_numpy()
    assert X.max() >= 3.0
    a = df.attrs
    assert a["status"] is kinetic.Status.NOT_APPLICABLE and not a["success"]
    assert "T_x < 0" in a["message"] and f"{X.max():.4g}" in a["message"]
    z = df["z"].to_numpy()[int(np.argmax(X))]
    assert f"z = {z:.3g} m" in a["message"]
    with pytest.raises(kinetic.SolverError, match="does not apply"):
        kinetic.raise_for_status(df)
    ok = kinetic.solve(N_A=1 / D ** 2, d=D, m=M, e=0.8, A=1e-3, f=50.0, closure=ANISO)
    assert ok.attrs["status"] is kinetic.Status.CONVERGED
    assert not any("T_x < 0" in n for n in ok.attrs["notes"])

"""The Garzo-Dufty closures: exact limits (elastic Enskog, Boltzmann), the printed
(GTSH12 / GD99) forms re-derived independently, the modified against the standard Sonine
approximation, the floor's Knudsen-layer anisotropy and friction's effective restitution."""

import math

import numpy as np
import pytest

import kinetic
from kinetic import closures as C
from kinetic import garzo_dufty as gd

D, M = 0.012, 9.048e-4
ES = [0.5, 0.8, 0.95]
PHIS = [1e-3, 0.1, 0.3, 0.45]


def _printed_kappa(phi, chi, e):
    """kappa* as printed (GTSH12 eqs. 7.14, 7.16, 7.17 without gas; GD99's collisional
    part), term by term, in the form of the papers (not the A0/A1/A2 regrouping)."""
    a2 = 16 * (1 - e) * (1 - 2 * e * e) / (81 - 17 * e + 30 * e * e * (1 - e))
    zeta = 5 / 12 * chi * (1 - e * e) * (1 + 3 / 16 * a2)
    nuk = (1 + e) / 3 * chi * (1 + 33 / 16 * (1 - e) + (947 - 579 * e) / 256 * a2)
    kk = 2 / 3 * (1 + 2 * a2 + 3 / 5 * phi * chi * (1 + e) ** 2
                  * (2 * e - 1 + a2 * (1 + e))) / (nuk - 2 * zeta)
    return (kk * (1 + 6 / 5 * phi * chi * (1 + e))
            + 256 / (25 * math.pi) * phi ** 2 * chi * (1 + e) * (1 + 7 / 16 * a2)), kk, zeta, nuk


def _printed_mu(phi, chi, dchi, e):
    """mu* as printed (GTSH12 eqs. 7.20, 7.22 without gas), dchi = d chi / d phi."""
    a2 = 16 * (1 - e) * (1 - 2 * e * e) / (81 - 17 * e + 30 * e * e * (1 - e))
    _, kk, zeta, nuk = _printed_kappa(phi, chi, e)
    muk = (kk * zeta * (1 + phi / chi * dchi) + 2 / 3 * a2
           + 4 / 5 * phi * chi * (1 + e) * (1 + phi / (2 * chi) * dchi)
           * (e * (e - 1) + a2 / 6 * (16 - 3 * e + 3 * e * e))) / (nuk - 1.5 * zeta)
    return muk * (1 + 6 / 5 * phi * chi * (1 + e))


@pytest.mark.parametrize("e", ES)
@pytest.mark.parametrize("phi", PHIS)
def test_kappa_regrouping_equals_printed_form(e, phi):
    # kappa* = A0/chi + A1 phi + A2 phi^2 chi is an exact regrouping of the printed form;
    # only round-off (1e-13) may separate them
    chi = float(C.g0_carnahan_starling(phi))
    assert float(gd.kappa_star(phi, chi, e)) == pytest.approx(_printed_kappa(phi, chi, e)[0],
                                                              rel=1e-13)


@pytest.mark.parametrize("e", ES)
@pytest.mark.parametrize("phi", PHIS)
def test_mu_equals_printed_form(e, phi):
    chi = float(C.g0_carnahan_starling(phi))
    dchi = float(C._dg0_carnahan_starling(phi))
    got = float(gd.mu_star(phi, chi, phi * dchi / chi, e))
    assert got == pytest.approx(_printed_mu(phi, chi, dchi, e), rel=1e-13)


@pytest.mark.parametrize("phi", PHIS)
def test_elastic_limit_is_chapman_enskog(phi):
    # e = 1: a2 = 0, zeta = 0, and the first-Sonine Enskog conductivity of elastic spheres,
    # (1/chi)(1 + 12 phi chi/5)^2 + (512/(25 pi)) phi^2 chi, which is eq. 19; mu* = 0
    chi = float(C.g0_carnahan_starling(phi))
    ce = (1 + 2.4 * phi * chi) ** 2 / chi + 512 / (25 * math.pi) * phi ** 2 * chi
    assert float(gd.kappa_star(phi, chi, 1.0)) == pytest.approx(ce, rel=1e-14)
    assert float(gd.mu_star(phi, chi, 0.3, 1.0)) == 0.0
    n = 6 * phi / (math.pi * D ** 3)
    cl = kinetic.get_closure("garzo_dufty")
    k19 = kinetic.conductivity(n, 2e-4, D, M, g0=cl.g0_of(phi))
    assert float(cl.conductivity_of(n, 2e-4, D, M, e=1.0)) == pytest.approx(float(k19),
                                                                          rel=1e-13)
    assert float(gd.a2_sonine(1.0)) == 0.0 and float(gd.zeta_star(1.0)) == 0.0


def test_a2_zeros_and_sign():
    # a2 = 16(1-e)(1-2e^2)/(...): zero at e = 1 and e = 1/sqrt(2), negative between,
    # positive below (the high-energy tail of strongly inelastic gases)
    assert abs(float(gd.a2_sonine(1 / math.sqrt(2)))) < 1e-16
    assert float(gd.a2_sonine(0.8)) < 0 < float(gd.a2_sonine(0.5))


def test_modified_equals_standard_where_a2_vanishes():
    # the two Sonine approximations differ only in the a2 coefficient of nu_kappa* (GSM07):
    # at e = 1/sqrt(2), a2 = 0 and they coincide; at e = 0.5 they differ
    e0 = 1 / math.sqrt(2)
    assert float(gd.nu_kappa_star(e0)) == pytest.approx(float(gd.nu_kappa_star(e0, False)),
                                                        rel=1e-15)
    assert float(gd.kappa_star(0, 1, 0.5, dilute=True)) != pytest.approx(
        float(gd.kappa_star(0, 1, 0.5, dilute=True, modified=False)), rel=0.05)


@pytest.mark.parametrize("e", ES + [0.2])
def test_dilute_limit_is_the_boltzmann_set(e):
    # phi -> 0 with chi -> 1: the Enskog coefficients tend to their Boltzmann limits, with
    # corrections O(phi) (checked at phi = 1e-9: 1e-8 relative)
    phi = 1e-9
    chi = float(C.g0_carnahan_starling(phi))
    L = phi * float(C._dg0_carnahan_starling(phi)) / chi
    assert float(gd.kappa_star(phi, chi, e)) == pytest.approx(
        float(gd.kappa_star(0, 1, e, dilute=True)), rel=1e-8)
    assert float(gd.mu_star(phi, chi, L, e)) == pytest.approx(
        float(gd.mu_star(0, 1, 0, e, dilute=True)), rel=1e-8)
    # and the dilute heat flux ratio mu*/kappa* < 1: the constant-pressure conductivity
    # kappa (1 - (mu n / kappa T) dln n/dln T|_P) stays positive (well-posed BVP)
    assert float(gd.mu_star(0, 1, 0, e, dilute=True)) < float(gd.kappa_star(0, 1, e, True))


@pytest.mark.parametrize("e", [0.5, 0.8, 0.95])
def test_steady_reference_is_the_moment_balance(e):
    """About a reference state that does not cool, the dilute heat flux is that of the
    steady heat-flux moment balance with hydrostatics: mu n / (kappa T) = a2 / (1 + 2 a2)
    (exact algebra, 1e-12), and kappa* = (2/3)(1 + 2 a2)/nu_kappa* (no cooling term)."""
    a2 = float(gd.a2_sonine(e))
    k = float(gd.kappa_coefficients(e, dilute=True, steady=True)[0])
    m = float(gd.mu_star(0.0, 1.0, 0.0, e, dilute=True, steady=True))
    assert m / k == pytest.approx(a2 / (1.0 + 2.0 * a2), rel=1e-12)
    assert k == pytest.approx((2.0 / 3.0) * (1.0 + 2.0 * a2) / float(gd.nu_kappa_star(e)),
                              rel=1e-12)


@pytest.mark.parametrize("phi", [0.05, 0.3])
def test_steady_reference_equals_chapman_enskog_when_elastic(phi):
    """At e = 1 nothing cools: the steady-reference coefficients are the published ones
    (1e-12), mu = 0; for e < 1 the steady conductivity is the lower one (the cooling term
    -2 zeta* leaves the denominator)."""
    chi = float(kinetic.g0_ma_ahmadi(phi))
    assert np.allclose(gd.kappa_coefficients(1.0, steady=True), gd.kappa_coefficients(1.0),
                       rtol=1e-12)
    assert float(gd.mu_star(phi, chi, 0.5, 1.0, steady=True)) == pytest.approx(0.0, abs=1e-12)
    assert gd.kappa_star(phi, chi, 0.8, steady=True) < gd.kappa_star(phi, chi, 0.8)


def test_knudsen_limit_option():
    """knudsen_limit: a bad value is a ValueError naming the field; in the collisionless top
    (Kn -> inf) mu n/(kappa T) tends to 0 (default) or to the moment balance's a2/(1 + 2 a2)
    (1e-9: the exobase factor there is 7e-12)."""
    import dataclasses
    with pytest.raises(ValueError, match="knudsen_limit='x'"):
        dataclasses.replace(kinetic.get_closure("garzo_dufty_knudsen"), knudsen_limit="x")
    d, m, g, e, T, n = 0.012, 9.048e-4, 9.81, 0.5, 1e-4, 1e-6  # n [m^-3]: a near vacuum
    a2 = float(gd.a2_sonine(e))
    for limit, want in (("collisionless", 0.0), ("moment_balance", a2 / (1 + 2 * a2))):
        cl = dataclasses.replace(kinetic.get_closure("garzo_dufty_knudsen"), knudsen_limit=limit)
        ratio = cl.mu_of(n, T, d, m, e, g=g) * n / (cl.conductivity_of(n, T, d, m, e) * T)
        assert float(ratio) == pytest.approx(want, abs=1e-9)


@pytest.mark.parametrize("e", [0.5, 0.8])
def test_moment_balance_top_is_a_power_law(e):
    """With knudsen_limit='moment_balance' the solved top (q -> 0, collisionless) follows
    q = 0 of the moment balance: T ~ n^(-a2/(1 + 2 a2)) (rising with height for a2 > 0),
    checked between x = 1 - 1e-4 and the cut to 1% of the exponent."""
    import dataclasses
    cl = dataclasses.replace(kinetic.get_closure("garzo_dufty_knudsen"),
                             knudsen_limit="moment_balance")
    r = kinetic.solve(N_A=1.0 / 0.012 ** 2, d=0.012, m=9.048e-4, e=e, A=1e-3, f=50.0,
                      closure=cl)
    assert r.attrs["status"] is kinetic.Status.CONVERGED
    p = kinetic.profile_at(r, [1 - 1e-4, 1 - 1e-6])
    slope = float(np.diff(np.log(p["T"]))[0] / np.diff(np.log(p["n"]))[0])
    a2 = float(gd.a2_sonine(e))
    assert slope == pytest.approx(-a2 / (1 + 2 * a2), rel=0.01)


def test_dissipation_with_a2():
    # gamma = (3/2) n T zeta0 = Lun's form times (1 + 3 a2/16)
    eta = np.linspace(0.01, 0.5, 20)
    n = 6 * eta / (math.pi * D ** 3)
    e = 0.5
    cl = kinetic.get_closure("garzo_dufty")
    ratio = cl.dissipation_of(n, 1e-4, D, M, e) / kinetic.dissipation(
        n, 1e-4, D, M, e, g0=cl.g0_of(eta), model="lun")
    np.testing.assert_allclose(ratio, 1 + 3 * float(gd.a2_sonine(e)) / 16, rtol=1e-13)
    # and from zeta*: (3/2) n T zeta* nu0, nu0 = (16/5) n d^2 sqrt(pi T/m)
    T = 1e-4
    nu0 = 16 / 5 * n * D ** 2 * np.sqrt(math.pi * T / M)
    np.testing.assert_allclose(cl.dissipation_of(n, T, D, M, e),
                               1.5 * n * T * cl.g0_of(eta) * float(gd.zeta_star(e)) * nu0,
                               rtol=1e-13)


def test_pressure():
    # garzo_dufty: GD99's p; garzo_dufty_knudsen: the vertical stress of a Gaussian with
    # T_z = X T, X = 1 + a (Grad's excess): P_zz = n T [X + 2(1+e) eta g0 (3 + 2X)/5]
    # (Grad-Enskog); the eta(P, T) inversion is the inverse of each
    eta = np.linspace(0.01, 0.6, 20)
    n = 6 * eta / (math.pi * D ** 3)
    pure = kinetic.get_closure("garzo_dufty")
    corr = kinetic.get_closure("garzo_dufty_knudsen")
    Z = gd.pressure_factor(eta, pure.g0_of(eta), 0.8)
    a = float(gd.normal_stress_coefficient(0.8))
    np.testing.assert_allclose(pure.pressure_of(n, 1e-4, D, 0.8), n * 1e-4 * Z, rtol=1e-13)
    np.testing.assert_allclose(corr.pressure_of(n, 1e-4, D, 0.8),
                               n * 1e-4 * (1 + a + (Z - 1) * (3 + 2 * (1 + a)) / 5), rtol=1e-13)
    for cl in (pure, corr):
        P = cl.pressure_of(n, 1e-4, D, 0.8)
        np.testing.assert_allclose(cl.eta_of(P, 1e-4, D, 0.8), eta, rtol=1e-10)


def test_normal_stress_coefficient():
    # (4/5) zeta*/nu_eta* = (4/3)(1-e)/(3-e) where a2 = 0 (e = 1 and e = 1/sqrt(2));
    # 0 for elastic spheres; grows with dissipation
    e0 = 1 / math.sqrt(2)
    assert float(gd.normal_stress_coefficient(e0)) == pytest.approx(
        4 / 3 * (1 - e0) / (3 - e0), rel=1e-14)
    assert float(gd.normal_stress_coefficient(1.0)) == 0.0
    a = [float(gd.normal_stress_coefficient(e)) for e in (0.95, 0.8, 0.5)]
    assert a[0] < a[1] < a[2] and a[0] == pytest.approx(4 / 3 * 0.05 / 2.05, rel=0.02)


def test_boltzmann_and_dilute_sets():
    # the dilute set is now the Boltzmann limit of eq. 19: (75/64) d^-2 sqrt(T/(pi m)) at
    # any density (it kept eq. 19's collisional terms beside an ideal-gas pressure before)
    n = np.array([1e2, 1e5, 1e6])
    k = kinetic.get_closure("dilute").conductivity_of(n, 1e-4, D, M)
    np.testing.assert_allclose(k, 75 / 64 / D ** 2 * math.sqrt(1e-4 / (math.pi * M)),
                               rtol=1e-14)
    b = kinetic.get_closure("boltzmann")
    np.testing.assert_allclose(b.conductivity_of(n, 1e-4, D, M, e=0.8),
                               float(gd.kappa_star(0, 1, 0.8, dilute=True)) * 75 / 64 / D ** 2
                               * math.sqrt(1e-4 / (math.pi * M)), rtol=1e-14)


# ---------------------------------------------------------------- floor anisotropy

@pytest.mark.parametrize("nu0", [1e-3, 0.02, 0.05])
def test_floor_anisotropy_small_amplitude(nu0):
    # r = 1 + (4/5) nu0^2 + O(nu0^4): the relative deviation of (r-1) is O(nu0^2)
    r = C.floor_anisotropy_from_nu(nu0)
    assert (r - 1) / (0.8 * nu0 ** 2) == pytest.approx(1.0, abs=3 * nu0 ** 2 + 1e-7)


@pytest.mark.parametrize("nu0", [0.3, 1.0, 3.0, 40.0])
def test_floor_anisotropy_solves_its_equation(nu0):
    # 1 - 1/r = X/(1 + 3X/2), X = (4/5) sqrt(pi/2) J(P0, r T)/(P0 sigma_z), checked with
    # the public exact flux; r < 3 (T_x >= 0)
    r = C.floor_anisotropy_from_nu(nu0)
    T0, P0, f = 1e-4, 2.0, 50.0
    A = nu0 * math.sqrt(T0 / M) / (2 * math.pi * f)
    J = float(kinetic.floor_flux_exact(P0, r * T0, M, A, f))
    X = 0.8 * math.sqrt(math.pi / 2) * J / (P0 * math.sqrt(r * T0 / M))
    assert 1 - 1 / r == pytest.approx(X / (1 + 1.5 * X), abs=1e-9)
    assert 1 < r < 3
    assert float(kinetic.floor_flux_anisotropic(P0, T0, M, A, f)) == pytest.approx(J, rel=1e-12)


# ---------------------------------------------------------------- friction, validation

def test_effective_restitution():
    # e - (3/2) mu exp(-3 mu): the largest reduction is at mu = 1/3, (1/2) e^-1
    assert gd.effective_restitution(0.9, 0.0) == 0.9
    mus = np.linspace(0.01, 2, 400)
    red = [0.9 - gd.effective_restitution(0.9, m) for m in mus]
    assert max(red) == pytest.approx(0.5 / math.e, rel=1e-4)
    assert mus[int(np.argmax(red))] == pytest.approx(1 / 3, abs=0.006)


def test_friction_is_the_effective_restitution_in_the_solver():
    from dataclasses import replace
    gdc = kinetic.get_closure("garzo_dufty")
    kw = dict(N_A=1.0 / D ** 2, d=D, m=M, A=1e-3, f=50.0)
    a = kinetic.solve(**kw, e=0.9, closure=replace(gdc, friction=0.9))
    b = kinetic.solve(**kw, e=gd.effective_restitution(0.9, 0.9), closure=gdc)
    assert a.attrs["status"] is kinetic.Status.CONVERGED
    np.testing.assert_allclose(a["T"], b["T"], rtol=1e-10)


@pytest.mark.parametrize("kw, match", [({"friction": -0.1}, "friction"),
                                       ({"friction": float("nan")}, "friction"),
                                       ({"knudsen": 1}, "knudsen"),
                                       ({"transport": "nope"}, "transport")])
def test_closure_validation(kw, match):
    with pytest.raises(ValueError, match=match):
        kinetic.Closure(**kw)


def test_rough_sphere_effective_restitution():
    # beta = -1 (smooth) and beta = +1 (perfectly rough: the tangential motion is reversed
    # elastically) lose nothing tangentially: e itself; in between more is lost, most near
    # the beta where eta (1 - eta) - eta^3/(q - eta) peaks
    for e in (0.5, 0.9):
        assert gd.effective_restitution_rough(e, -1.0) == pytest.approx(e, rel=1e-14)
        assert gd.effective_restitution_rough(e, 1.0) == pytest.approx(e, rel=1e-12)
        assert gd.effective_restitution_rough(e, 0.0) < e
    # beta = 0, q = 2/5: eta = 1/7, loss 4 (6/49 - (1/343)/(9/35)) = 0.444; e = 0.9 -> 0.605
    assert gd.effective_restitution_rough(0.9, 0.0) == pytest.approx(
        math.sqrt(1 - (0.19 + 4 * (6 / 49 - (1 / 343) / (9 / 35)))), rel=1e-12)
    with pytest.raises(ValueError, match="tangential_restitution"):
        kinetic.Closure(tangential_restitution=1.5)


def test_constant_pressure_conductivity_positive():
    # the BVP divides by 1 - c, c = (mu n / (kappa T)) (d ln eta / d ln T at fixed P): for the
    # set's coefficients c stays below 0.85 for all e in [0, 1] and eta up to close packing
    # (the exobase weight only lowers it), so the first-order system is never singular
    cl = kinetic.get_closure("garzo_dufty_knudsen")  # (the normal stress only lowers c)
    eta = np.linspace(1e-6, 0.6435, 2000)
    eps = 1 - eta / C.ETA_MA_AHMADI
    g, dl = cl._g0_and_slope(eta, eps)
    for e in np.linspace(0.0, 1.0, 21):
        r = gd.mu_star(eta, g, eta * dl, e) / gd.kappa_star(eta, g, e)
        zc = cl._zcoef(e)
        Z = cl._z0(e) + zc * eta * g
        c = r * eps / (eps * (1 + zc * g * (1 + eta * dl) * eta / Z))
        assert np.all(c < 0.86)


def test_walton_average():
    # Walton's law averaged over impact angles: every impact sticking (mu = inf) is the
    # constant-beta form; mu = 0 is smooth; at mu = 0.9, e = 0.9 only impacts beyond ~77 deg
    # slide, so the result stays within 0.01 of the all-sticking one
    for b0 in (-0.37, 0.0, 0.4):
        assert gd.effective_restitution_walton(0.9, math.inf, b0) == pytest.approx(
            gd.effective_restitution_rough(0.9, b0), rel=1e-12)
        assert gd.effective_restitution_walton(0.9, 0.0, b0) == pytest.approx(0.9, rel=1e-14)
        assert abs(gd.effective_restitution_walton(0.9, 0.9, b0)
                   - gd.effective_restitution_rough(0.9, b0)) < 0.01
    cl = kinetic.Closure(friction=0.9, tangential_restitution=0.4)
    assert cl.effective_e(0.9) == pytest.approx(gd.effective_restitution_walton(0.9, 0.9, 0.4))
    assert kinetic.Closure(tangential_restitution=0.4).effective_e(0.9) == 0.9
    with pytest.raises(ValueError, match="friction=inf"):
        kinetic.Closure(friction=math.inf)



@pytest.mark.parametrize("form", ["exobase", "bosanquet"])
def test_knudsen_factor_limits(form):
    """Both forms of the weight of mu: 1 in the hydrodynamic limit (Kn -> 0, to 1e-9 at
    Kn = 1e-10 for the exobase form's exponential, 1e-9 for Bosanquet's 1/(1+Kn)), 1/Kn above
    the exobase (Kn = 1e6: relative 1e-6, the next terms are O(1/Kn)), and at the exobase
    Kn = 1 exactly 1 - 1/e or 1/2."""
    g, T = 9.81, 1e-4
    def at_kn(kn):  # n giving this Knudsen number: Kn = m g / (sqrt 2 pi d^2 n T)
        n = M * g / (math.sqrt(2) * math.pi * D * D * T * kn)
        return float(C.knudsen_factor(n, T, D, M, g, form=form))
    assert at_kn(1e-10) == pytest.approx(1.0, abs=1e-9)
    assert at_kn(1e6) * 1e6 == pytest.approx(1.0, rel=2e-6)
    assert at_kn(1.0) == pytest.approx(1 - math.exp(-1) if form == "exobase" else 0.5,
                                       rel=1e-12)
    with pytest.raises(ValueError, match="form"):
        C.knudsen_factor(1e5, T, D, M, g, form="sigmoid")
    with pytest.raises(ValueError, match="knudsen_weight"):
        C.Closure(knudsen_weight="sigmoid")


def test_closure_mu_of_uses_the_closures_weight():
    """mu_of with gravity carries the set's form of the weight, at the barometric height of
    the vertical temperature (T_z = (1 + a) T for the two-temperature set at its local
    limit): the ratio of the two forms' mu equals the ratio of the factors (round-off)."""
    from dataclasses import replace
    cl = kinetic.get_closure("garzo_dufty_anisotropic")
    clb = replace(cl, knudsen_weight="bosanquet")
    n, T = np.array([1e3, 1e5, 3e5]), 1e-4  # eta up to 0.27
    eta = math.pi * n * D ** 3 / 6
    g0 = cl.g0_of(eta)
    r = clb.mu_of(n, T, D, M, 0.8, g=9.81) / cl.mu_of(n, T, D, M, 0.8, g=9.81)
    Tz = T * cl.vertical_anisotropy(0.8)
    assert Tz > T
    f = (C.knudsen_factor(n, Tz, D, M, 9.81, g0, "bosanquet")
         / C.knudsen_factor(n, Tz, D, M, 9.81, g0, "exobase"))
    np.testing.assert_allclose(r, f, rtol=1e-12)

"""Closures of the kinetic model: identities, limits, the floor flux against a direct
numerical average, and the eta(P, T) inversion."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import quad

import kinetic
from kinetic import closures as C

D, M = 0.012, 9.048e-4


def test_carnahan_starling_pressure_identity():
    # eq. 20 with its denominator corrected to (1 - eta)^3 equals n T (1 + 4 eta g0):
    # an algebraic identity, so only round-off (1e-12 relative) may separate them.
    eta = np.linspace(1e-6, 0.95, 400)
    n = 6 * eta / (math.pi * D ** 3)
    T = 1e-4
    printed = (6 / (math.pi * D ** 3)) * eta * (1 + eta + eta ** 2 - eta ** 3) / (1 - eta) ** 3 * T
    P = kinetic.pressure(n, T, D, e=0.25, closure="paper")
    np.testing.assert_allclose(P, n * T * (1 + 4 * eta * C.g0_carnahan_starling(eta)), rtol=1e-12)
    np.testing.assert_allclose(P, printed, rtol=1e-12)


def test_inelastic_pressure_factor():
    eta = np.linspace(0.01, 0.6, 50)
    n = 6 * eta / (math.pi * D ** 3)
    e = 0.25
    P = kinetic.pressure(n, 1.0, D, e=e, closure="lun")
    G = eta * C.g0_lun_savage(eta)
    np.testing.assert_allclose(P, n * (1 + 2 * (1 + e) * G), rtol=1e-13)


def test_conductivity_dilute_limit():
    # (75/64) d^-2 sqrt(T/(pi m)); the corrections are O(eta) (relative 4.8 eta from the
    # (45/8) eta term), so at eta = 1e-9 the ratio is 1 within 1e-8.
    T = np.array([1e-6, 1e-3, 1.0])
    eta = 1e-9
    n = 6 * eta / (math.pi * D ** 3)
    k = kinetic.conductivity(n, T, D, M)
    np.testing.assert_allclose(k / ((75 / 64) / D ** 2 * np.sqrt(T / (math.pi * M))), 1.0,
                               rtol=1e-8)


def test_conductivity_printed_form_eq19():
    # eq. 19 as printed, 4 M G P d / (sqrt(pi m) (1+4G) T^1/2), with the elastic CS pressure
    eta = np.linspace(0.01, 0.6, 30)
    n = 6 * eta / (math.pi * D ** 3)
    T = 3e-5
    G = eta * C.g0_carnahan_starling(eta)
    Mf = 1 + (9 * math.pi / 32) * (1 + 5 / (12 * G)) ** 2
    P = kinetic.pressure(n, T, D, closure="paper")
    printed = 4 * Mf * G * P * D / (math.sqrt(math.pi * M) * (1 + 4 * G) * math.sqrt(T))
    np.testing.assert_allclose(kinetic.conductivity(n, T, D, M), printed, rtol=1e-12)


def test_dissipation_forms():
    eta = np.linspace(0.01, 0.6, 30)
    n = 6 * eta / (math.pi * D ** 3)
    T, e = 2e-5, 0.25
    gp = kinetic.dissipation(n, T, D, M, e, model="paper")
    gl = kinetic.dissipation(n, T, D, M, e, model="lun")
    np.testing.assert_allclose(gp / gl, 2 / (1 + e), rtol=1e-13)  # 1.6 at e = 0.25
    G = eta * C.g0_carnahan_starling(eta)
    np.testing.assert_allclose(gp, 24 / math.sqrt(math.pi) * (1 - e) * G * n * T ** 1.5
                               / (math.sqrt(M) * D), rtol=1e-13)


def test_dense_g0_diverge_at_rcp():
    assert C.g0_lun_savage(0.0) == 1.0
    assert C.g0_lun_savage(0.6399) > 1e5
    assert C.g0_torquato(0.3) == pytest.approx(C.g0_carnahan_starling(0.3), rel=1e-14)
    # continuous at the freezing point
    assert C.g0_torquato(0.49 + 1e-12) == pytest.approx(C.g0_carnahan_starling(0.49), rel=1e-9)
    assert kinetic.get_closure("dense").eta_max == 0.64
    assert kinetic.get_closure("paper").eta_max == 1.0


# ---------------------------------------------------------------- floor flux

def _direct_flux(P0, T0, m, A, f, e_w):
    """Direct numerical average: phase (adaptive quad) x Maxwellian (adaptive quad).

    At phase theta the floor moves at V = A w cos(theta); a particle with vertical velocity
    v < V hits it at the rate n0 (V - v) f(v) and leaves with V + e_w (V - v).
    """
    sig = math.sqrt(T0 / m)
    n0 = P0 / T0
    Aw = 2 * math.pi * A * f
    scale = n0 * m * (sig + Aw) ** 3  # the flux scale, for an absolute tolerance

    def at_phase(theta):
        V = Aw * math.cos(theta)

        def integrand(v):
            c = V - v
            gain = 0.5 * m * ((V + e_w * c) ** 2 - v ** 2)
            return n0 * c * math.exp(-0.5 * (v / sig) ** 2) / (math.sqrt(2 * math.pi) * sig) * gain

        return quad(integrand, min(V, 0.0) - 14 * sig, V, epsabs=1e-13 * scale, epsrel=1e-11,
                    limit=200)[0]

    return quad(at_phase, 0, 2 * math.pi, epsabs=0, epsrel=1e-10, limit=200)[0] / (2 * math.pi)


@pytest.mark.validate
@pytest.mark.parametrize("nu0", [0.05, 0.5, 2.0, 8.0])
@pytest.mark.parametrize("e_w", [1.0, 0.6])
def test_floor_flux_exact_vs_direct_average(nu0, e_w):
    # the exact form claims validity for every amplitude; the brief asks 0.5%, the closed
    # form and the phase quadrature are in fact good to the direct quadrature's 1e-8.
    m, T0, P0, f = M, 2e-5, 3.0, 50.0
    A = nu0 * math.sqrt(T0 / m) / (2 * math.pi * f)
    J = float(kinetic.floor_flux_exact(P0, T0, m, A, f, e_w))
    Jd = _direct_flux(P0, T0, m, A, f, e_w)
    assert J == pytest.approx(Jd, rel=1e-7)


@pytest.mark.validate
@pytest.mark.parametrize("nu0", [0.02, 0.1, 0.2])
def test_floor_flux_small_amplitude_where_valid(nu0):
    # claimed valid (within 0.5%) for nu0 = A w / sqrt(T0/m) <= 0.2; its error is
    # nu0^2 / 8 + O(nu0^4) for an elastic floor, which the test checks too (to 5% of it).
    m, T0, P0, f = M, 2e-5, 3.0, 50.0
    A = nu0 * math.sqrt(T0 / m) / (2 * math.pi * f)
    Jd = _direct_flux(P0, T0, m, A, f, 1.0)
    Js = float(kinetic.floor_flux_small(P0, T0, m, A, f, 1.0))
    assert abs(Js / Jd - 1) <= 0.005
    assert (1 - Js / Jd) == pytest.approx(nu0 ** 2 / 8, rel=0.05)
    # the paper's eq. 23 made dimensionally right, for an elastic floor: sqrt(2/pi) P0 2<V^2> / sqrt(T0/m)
    V2 = 0.5 * (2 * math.pi * A * f) ** 2
    assert Js == pytest.approx(math.sqrt(2 / math.pi) * P0 * 2 * V2 / math.sqrt(T0 / m), rel=1e-13)


@pytest.mark.parametrize("e_w", [0.9, 0.5])
def test_floor_flux_small_inelastic_floor(e_w):
    # inelastic floor: gain 2(1+e_w)<V^2> against loss (1-e_w^2)(sigma^2 + 1.5<V^2>); the
    # 1.5<V^2> term (same order as the gain) is missing from the usual small-amplitude form.
    # At nu0 = A w / sigma = 0.1 the loss dominates (J < 0: the floor cools the gas); the
    # corrected form is O(nu0^4) = 1e-4 from the direct average, the usual form O(nu0^2).
    m, f, P0 = M, 50.0, 3.0
    sig = 0.1
    T0 = m * sig ** 2
    A = 0.1 * sig / (2 * math.pi * f)
    Jd = _direct_flux(P0, T0, m, A, f, e_w)
    Js = float(kinetic.floor_flux_small(P0, T0, m, A, f, e_w))
    V2 = 0.5 * (2 * math.pi * A * f) ** 2
    notes = math.sqrt(2 / math.pi) * P0 * ((1 + e_w) * V2 - (1 - e_w ** 2) * T0 / (2 * m)) / sig
    # the corrected small form is O(nu0^4) away; the notes form misses a term O(nu0^2)
    assert abs(Js - Jd) <= 1e-3 * abs(Jd)
    assert abs(notes - Jd) > 10 * abs(Js - Jd)


def test_floor_flux_large_amplitude_limit():
    # A w >> sigma, elastic: each upward sweep hits particles at rest: (4/(3 pi)) P0 (Aw)^3/sigma^2
    m, T0, P0, f = M, 1e-9, 2.0, 100.0
    sig = math.sqrt(T0 / m)
    A = 400 * sig / (2 * math.pi * f)
    Aw = 2 * math.pi * A * f
    J = float(kinetic.floor_flux_exact(P0, T0, m, A, f))
    lead = 4 / (3 * math.pi) * P0 * Aw ** 3 / sig ** 2 + 2 / math.pi * P0 * Aw
    assert J == pytest.approx(lead, rel=1e-6)


def test_floor_flux_vectorised():
    T0 = np.array([1e-6, 1e-5, 1e-4])
    J = kinetic.floor_flux_exact(3.0, T0, M, 1e-3, 50.0)
    assert J.shape == (3,)
    for t, j in zip(T0, J):
        assert j == pytest.approx(float(kinetic.floor_flux_exact(3.0, t, M, 1e-3, 50.0)), rel=1e-13)


# ---------------------------------------------------------------- inversion

@given(eta_frac=st.floats(1e-6, 0.999), logT=st.floats(-12, 0),
       name=st.sampled_from(["paper", "dense", "lun", "torquato", "garzo_dufty",
                             "garzo_dufty_knudsen"]),
       e=st.floats(0.0, 1.0))
def test_eta_inversion_round_trip(eta_frac, logT, name, e):
    cl = kinetic.get_closure(name)
    eta = eta_frac * cl.eta_max
    T = 10.0 ** logT
    n = 6 * eta / (math.pi * D ** 3)
    P = kinetic.pressure(n, T, D, e=e, closure=cl)
    back = float(kinetic.eta_from_pressure(P, T, D, e=e, closure=cl))
    # relative 1e-9 in eta; near the divergence only 1 - eta/eta_max is ill-represented
    assert back == pytest.approx(eta, rel=1e-9)


def test_eta_inversion_limits_and_vectorised():
    P = np.array([0.0, 1e-20, 1.0, 1e6, 1e15])
    eta = kinetic.eta_from_pressure(P, 1e-6, D, 0.25, "dense")
    assert eta[0] == 0.0
    assert np.all(np.diff(eta) > 0) and eta[-1] < 0.64
    with pytest.raises(ValueError):
        kinetic.eta_from_pressure(1.0, 0.0, D)


def test_closure_sets_and_coercion():
    assert set(kinetic.CLOSURE_SETS) == {"paper", "dense", "lun", "torquato", "garzo_dufty",
                                         "garzo_dufty_knudsen", "garzo_dufty_anisotropic"}
    assert kinetic.get_closure("dilute") is kinetic.LIMIT_SETS["dilute"]
    p = kinetic.get_closure("paper")
    assert (p.g0, p.pressure, p.dissipation, p.floor_flux) == (
        C.G0Model.CARNAHAN_STARLING, C.PressureModel.ELASTIC, C.DissipationModel.PAPER,
        C.FloorFluxModel.SMALL_AMPLITUDE)
    c = kinetic.Closure(g0="cs", pressure="inelastic", dissipation="lun", floor_flux="exact")
    assert c.g0 is C.G0Model.CARNAHAN_STARLING
    with pytest.raises(ValueError, match="g0"):
        kinetic.Closure(g0="nonsense")
    with pytest.raises(ValueError, match="closure"):
        kinetic.get_closure("nonsense")
    with pytest.raises(ValueError, match="e_w"):
        kinetic.floor_flux_small(1.0, 1.0, 1.0, 1e-3, 10.0, e_w=1.5)


def test_ma_ahmadi_g0():
    # the virial series of g0 to eta^3: 1 + 2.5 eta + 4.5904 eta^2 + (4.515439 + 0.678021
    # * 3 / 0.64356^3) eta^3 (the divergence factor's expansion), against the exact
    # coefficients 4.5913 and 7.055 (from the hard-sphere virial coefficients B3..B5):
    # 0.1% at eta = 0.01; within 2% of Carnahan-Starling to freezing; diverges at 0.64356
    eta = 0.01
    series = 1 + 2.5 * eta + 4.5913 * eta ** 2 + 7.055 * eta ** 3
    assert float(C.g0_ma_ahmadi(eta)) == pytest.approx(series, rel=2e-6)
    e = np.linspace(0.01, 0.49, 50)
    assert np.max(np.abs(C.g0_ma_ahmadi(e) / C.g0_carnahan_starling(e) - 1)) < 0.02
    assert float(C.g0_ma_ahmadi(0.6435)) > 100
    cl = kinetic.get_closure("garzo_dufty")
    assert cl.eta_max == pytest.approx(0.64356)
    # its d ln g0/d eta (used by the solver and by mu) against a centred difference with
    # relative step 1e-6 (truncation ~1e-12 x curvature, round-off ~1e-10): 1e-7
    eta = np.linspace(0.01, 0.64, 500)
    g, dl = cl._g0_and_slope(eta, 1 - eta / 0.64356)
    h = 1e-6 * eta
    fd = (np.log(C.g0_ma_ahmadi(eta + h)) - np.log(C.g0_ma_ahmadi(eta - h))) / (2 * h)
    assert np.max(np.abs(fd / dl - 1)) < 1e-7


def test_torquato_rounding_is_small_and_smooth():
    # the solver's Torquato g0 rounds the slope kink at 0.49 over +-0.005: g0 moves by at
    # most ~ (slope jump 1.45) x width x 0.07 = 5e-4 relative, and d ln g0/d eta is
    # continuous (checked against a finite difference of the rounded g0).
    cl = kinetic.get_closure("torquato")
    eta = np.linspace(0.3, 0.63, 3301)
    g, dl = cl._g0_and_slope(eta, 1 - eta / 0.64)
    assert np.max(np.abs(g / C.g0_torquato(eta) - 1)) < 6e-4
    fd = np.gradient(np.log(g), eta)
    assert np.max(np.abs(fd[1:-1] / dl[1:-1] - 1)) < 1e-3


def test_even_floor_kernel_is_the_sum_of_both_floor_directions():
    # an algebraic identity (Phi(-nu) = 1 - Phi(nu), phi even): equal to round-off, relative to
    # the larger of the two terms summed
    from kinetic.floor import _flux_kernel, _flux_kernel_even
    nu = np.linspace(-30.0, 30.0, 4001)
    for e_w in (1.0, 0.7, 0.0):
        a, b = _flux_kernel(nu, e_w), _flux_kernel(-nu, e_w)
        scale = np.maximum(np.abs(a), np.abs(b)) + 1e-300
        assert np.all(np.abs(_flux_kernel_even(nu, e_w) - (a + b)) <= 1e-12 * scale)

"""The floor root finder against a brute-force dense scan plus bisection (hypothesis).

Guarantee under test (ed_bed.floor_events): the first t >= t0 at which the gap goes from > 0 to
<= 0 is returned, none missed, none early.
"""
import math

import numpy as np
from hypothesis import given, settings, strategies as st

from ed_bed.floor_events import (floor_acc, floor_contact_time, floor_pos, takeoff_time,
                                 _last_descend_time)

G = 9.81
R = 0.006


def gap(t, t0, z0, vz0, A, w, phi):
    tau = t - t0
    return (z0 - R) + tau * (vz0 - 0.5 * G * tau) - A * math.sin(w * t + phi)


def brute(t0, z0, vz0, A, w, phi, n=40000):
    """Dense scan from t0 to where the parabola is certainly below the floor, then bisection."""
    tb = t0 + _last_descend_time(z0 - R, vz0, G, -A)
    ts = np.linspace(t0, tb, n)
    tau = ts - t0
    f = (z0 - R) + tau * (vz0 - 0.5 * G * tau) - A * np.sin(w * ts + phi)
    k = int(np.argmax(f <= 0.0))
    if f[k] > 0:
        return math.inf
    lo, hi = ts[k - 1], ts[k]
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if gap(mid, t0, z0, vz0, A, w, phi) > 0:
            lo = mid
        else:
            hi = mid
    return hi


@settings(deadline=None, max_examples=150, derandomize=True)
@given(A=st.floats(1e-4, 1e-2), f=st.floats(5.0, 200.0), phi=st.floats(0.0, 2 * math.pi),
       h=st.floats(1e-7, 0.03), vz0=st.floats(-2.0, 2.0), t0=st.floats(0.0, 10.0))
def test_first_root_matches_dense_scan(A, f, phi, h, vz0, t0):
    w = 2 * math.pi * f
    z0 = R + floor_pos(t0, A, w, phi) + h  # gap h > 0 at t0
    r, recheck = floor_contact_time(t0, z0, vz0, R, G, A, w, phi, math.inf)
    assert recheck == math.inf  # with gravity the window is always bounded
    rb = brute(t0, z0, vz0, A, w, phi)
    assert r < math.inf  # with gravity a contact always comes
    # never early: the gap is > 0 at every scanned time before r, and <= 0 at r
    assert gap(r, t0, z0, vz0, A, w, phi) <= 0.0
    if rb < math.inf:
        # both bisect the same floating-point function; the time of a root is ill-conditioned
        # by 1/|f'| there, so allow the round-off of f (a few 1e-18 m) over |f'|.
        tau = rb - t0
        fp = abs(vz0 - G * tau - A * w * math.cos(w * rb + phi))
        tol = 1e-12 + 1e-16 / max(fp, 1e-300)
        assert abs(r - rb) <= tol, (r, rb, fp)
    else:
        # the scan missed a shallow dip; the finder's root must be such a graze
        ts = np.linspace(r - 1e-4, r + 1e-4, 2001)
        assert min(gap(t, t0, z0, vz0, A, w, phi) for t in ts) > -1e-9


@settings(deadline=None, max_examples=60, derandomize=True)
@given(A=st.floats(1e-4, 1e-2), f=st.floats(5.0, 200.0), phi=st.floats(0.0, 2 * math.pi),
       t0=st.floats(0.0, 10.0))
def test_takeoff_where_floor_acceleration_is_minus_g(A, f, phi, t0):
    w = 2 * math.pi * f
    gam = A * w * w / G
    tt = takeoff_time(t0, G, A, w, phi)
    if gam <= 1:
        assert tt == math.inf
        return
    assert t0 <= tt < t0 + 1.0 / f + 1e-12
    # s''(tt) = -g and falling: sin(phase) = 1/Gamma with cos(phase) > 0
    assert abs(floor_acc(tt, A, w, phi) + G) <= 1e-9 * G * max(1.0, gam) * (1 + w * tt * 1e-6)
    assert math.cos(w * tt + phi) > 0


def test_separating_sphere_is_not_found_again_at_t0():
    # just after an impact: gap 0 (to round-off), rebound speed > 0 in the floor frame
    A, w, phi, t0 = 0.001, 2 * math.pi * 30, 0.3, 0.7
    z0 = R + floor_pos(t0, A, w, phi)
    v = A * w * math.cos(w * t0 + phi) + 0.1
    r, _ = floor_contact_time(t0, z0, v, R, G, A, w, phi, math.inf)
    assert r > t0 + 1e-3


def test_grazing_zero_speed_landing_with_floor_receding():
    # e_w = 0 landing where s'' < -g: the sphere leaves with the floor's velocity; the gap grows
    A, f, phi = 0.002, 30.0, 0.0
    w = 2 * math.pi * f
    t0 = (math.pi / 2) / w  # s'' = -A w^2 < -g at the crest
    z0 = R + floor_pos(t0, A, w, phi)
    v = A * w * math.cos(w * t0 + phi)
    r, _ = floor_contact_time(t0, z0, v, R, G, A, w, phi, math.inf)
    assert r > t0
    assert gap(0.5 * (t0 + r), t0, z0, v, A, w, phi) > 0


@settings(deadline=None, max_examples=100, derandomize=True)
@given(h=st.floats(1e-9, 1.0), vz0=st.floats(-3.0, 3.0), t0=st.floats(0.0, 100.0))
def test_still_floor_root_is_the_parabola_root(h, vz0, t0):
    # A = 0: the contact is exactly where the window's certain bound lies; it must not be lost
    # to the round-off of the gap there (a sphere at rest once fell through a still floor)
    z0 = R + h
    r, _ = floor_contact_time(t0, z0, vz0, R, G, 0.0, 0.0, 0.0, math.inf)
    exact = t0 + (vz0 + math.sqrt(vz0 * vz0 + 2 * G * h)) / G
    assert r < math.inf
    assert abs(r - exact) <= 1e-12 * max(1.0, exact)
    assert gap(r, t0, z0, vz0, 0.0, 0.0, 0.0) <= 0.0


@settings(deadline=None, max_examples=100, derandomize=True)
@given(A=st.sampled_from([0.0, 0.001]), u=st.floats(1e-6, 2.0), t0=st.floats(0.0, 10.0),
       at_trough=st.booleans())
def test_rebound_from_the_floor_finds_the_next_impact(A, u, t0, at_trough):
    # just after a bounce (gap 0) the next impact must be found, also where the floor is at
    # its lowest (the certain-contact level -A is then the sphere's own level)
    f = 20.0
    w = 2 * math.pi * f
    phi = 0.0
    if at_trough and A > 0:
        phi = -math.pi / 2 - w * t0  # s(t0) = -A
    z0 = R + floor_pos(t0, A, w, phi)
    vz0 = A * w * math.cos(w * t0 + phi) + u
    r, _ = floor_contact_time(t0, z0, vz0, R, G, A, w, phi, math.inf)
    assert t0 < r < math.inf
    if A == 0.0:
        assert abs((r - t0) - 2 * vz0 / G) <= 1e-12 * max(1.0, r)

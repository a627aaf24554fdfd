"""One sphere on the vibrating floor against an independent high-precision (mpmath) computation
of the exact impact map, and the riding state of a gently dropped sphere."""
import math

import mpmath as mp
import numpy as np
import pytest

import ed_bed
from ed_bed.engine import K_FLOOR, K_TAKEOFF

G = 9.81
R = 0.006
mp.mp.dps = 40


class ExactMap:
    """Impact-to-impact map of a sphere on s(t) = A sin(w t + phi), in 40-digit arithmetic.

    Independent of the engine: the next impact is found by a dense scan of the gap at 1/4000 of
    a floor period and a 200-step bisection in mpmath; the rule v' - s' = -e (v - s'); with e = 0
    a sphere landing while s'' >= -g rides until sin(w t + phi) = 1/Gamma (rising phase)."""

    def __init__(self, A, f, phi, e):
        self.A, self.w, self.phi, self.e = mp.mpf(A), 2 * mp.pi * mp.mpf(f), mp.mpf(phi), mp.mpf(e)
        self.g = mp.mpf(G)
        self.R = mp.mpf(R)

    def s(self, t):
        return self.A * mp.sin(self.w * t + self.phi)

    def sv(self, t):
        return self.A * self.w * mp.cos(self.w * t + self.phi)

    def sa(self, t):
        return -self.A * self.w ** 2 * mp.sin(self.w * t + self.phi)

    def gap(self, t, t0, z0, v0):
        tau = t - t0
        return z0 - self.R + v0 * tau - self.g * tau ** 2 / 2 - self.s(t)

    def next_impact(self, t0, z0, v0):
        h = 2 * mp.pi / self.w / 4000
        a = t0
        fa = None
        while True:
            b = a + h
            fb = self.gap(b, t0, z0, v0)
            if fb <= 0 and (fa is None or fa > 0 or a == t0):
                break
            a, fa = b, fb
        lo, hi = a, b
        for _ in range(200):
            mid = (lo + hi) / 2
            if self.gap(mid, t0, z0, v0) > 0:
                lo = mid
            else:
                hi = mid
        return hi, v0 - self.g * (hi - t0)

    def takeoff(self, t):
        gam = self.A * self.w ** 2 / self.g
        th1 = mp.asin(1 / gam)
        m = mp.ceil((self.w * t + self.phi - th1) / (2 * mp.pi))
        return (th1 + 2 * mp.pi * m - self.phi) / self.w

    def run(self, t0, z0, v0, n):
        """Returns the list of (kind, t, v after) events: 'floor' or 'takeoff'."""
        out = []
        t, z, v = mp.mpf(t0), mp.mpf(z0), mp.mpf(v0)
        while len(out) < n:
            ti, vi = self.next_impact(t, z, v)
            V = self.sv(ti)
            vn = V - self.e * (vi - V)
            out.append(("floor", ti, vn))
            t, z, v = ti, self.s(ti) + self.R, vn
            if self.e == 0 and self.sa(ti) >= -self.g:
                to = self.takeoff(ti)
                t, z, v = to, self.s(to) + self.R, self.sv(to)
                out.append(("takeoff", to, v))
        return out[:n]


def run_engine(A, f, phi, e, z0, n_events, t_end, sticking=None, v0=0.0, t0=0.0):
    floor = ed_bed.Floor(amplitude=A, frequency=f, phase=phi, restitution=e)
    scene = ed_bed.Scene(radius=[R], density=1000.0, restitution=0.25,
                         box=ed_bed.Box(0.08, 0.08, 1.0), floor=floor)
    state = ed_bed.State.from_arrays(scene, x=[[0.04, 0.04, z0]], v=[[0, 0, v0]], t=t0)
    sim = ed_bed.Simulation(scene, state, ed_bed.Options(trace=4 * n_events + 100,
                                                         sticking_threshold=sticking))
    sim.advance_to(t_end)
    tr = sim.trace()
    keep = (tr["kind"] == K_FLOOR) | (tr["kind"] == K_TAKEOFF)
    return sim, {k: (v[keep] if isinstance(v, np.ndarray) else v) for k, v in tr.items()}


def test_period_one_orbit_ew_half_matches_exact_map():
    # e_w = 0.5, n = 1: the period-1 orbit (impact phase cos = pi (1-e) / ((1+e) Gamma), launch
    # speed g / (2 f); exact, since every impact meets the floor at the same height) exists for
    # Gamma >= 1.047 and is stable at Gamma = 1.3 (30 Hz). Start on it with a 2 % faster launch:
    # the map returns to the orbit, so the round-off does not grow over 20 bounces.
    f, e, gam = 30.0, 0.5, 1.3
    w = 2 * math.pi * f
    A = gam * G / w ** 2
    t0 = math.acos(math.pi * (1 - e) / ((1 + e) * gam)) / w
    z0 = R + A * math.sin(w * t0)
    v0 = 1.02 * G / (2 * f)
    sim, tr = run_engine(A, f, 0.0, e, z0, 20, t0 + 0.9, v0=v0, t0=t0)
    ref = ExactMap(A, f, 0.0, e).run(t0, z0, v0, 20)
    assert len(tr["t"]) >= 20
    for k in range(20):
        kind, t, v = ref[k]
        assert tr["kind"][k] == K_FLOOR
        # 1e-9 relative: the engine's roots are exact to a few ulps
        assert abs(tr["t"][k] - float(t)) <= 1e-9 * float(t)
        assert abs(tr["v"][k, 2] - float(v)) <= 1e-9 * abs(float(v))
    # back on the period-1 orbit: one impact per floor period
    dt = np.diff(tr["t"][12:20])
    assert np.allclose(dt, 1.0 / f, rtol=1e-4)
    assert abs(sim.ledger.residual) <= 1e-12 * sim.ledger.flowed


def test_ew_zero_takes_off_at_sin_phase_one_over_gamma():
    f, e = 25.0, 0.0
    w = 2 * math.pi * f
    gam = 2.0
    A = gam * G / w ** 2
    z0 = R + A + 0.002
    sim, tr = run_engine(A, f, 0.0, e, z0, 20, 0.9)
    ref = ExactMap(A, f, 0.0, e).run(0.0, z0, 0.0, 20)
    assert len(tr["t"]) >= 20
    for k in range(20):
        kind, t, v = ref[k]
        assert tr["kind"][k] == (K_FLOOR if kind == "floor" else K_TAKEOFF)
        assert abs(tr["t"][k] - float(t)) <= 1e-9 * float(t)
        assert abs(tr["v"][k, 2] - float(v)) <= 1e-9 * max(abs(float(v)), A * w)
    off = tr["t"][tr["kind"] == K_TAKEOFF]
    assert off.size >= 5
    # sin(phase) = 1/Gamma at every take-off, cos > 0 (floor decelerating through -g)
    assert np.allclose(np.sin(w * off), 1.0 / gam, rtol=0, atol=1e-12)
    assert np.all(np.cos(w * off) > 0)


@pytest.mark.parametrize("gam", [1.5, 0.6])
def test_gentle_drop_stops_chattering_rides_and_takes_off(gam):
    f, e = 20.0, 0.5
    w = 2 * math.pi * f
    A = gam * G / w ** 2
    z0 = R + A + 2e-4  # dropped from 0.2 mm above the floor's crest
    sim, tr = run_engine(A, f, 0.0, e, z0, 400, 0.5)
    led = sim.ledger
    # the accumulation of impacts is cut: a bounded number of events, and riding reached
    assert led.events < 2000
    assert led.riding_entries >= 1
    first_ride = int(np.argmax(tr["riding"]))
    assert tr["riding"][first_ride]
    if gam > 1:
        # the next event of the riding sphere is its take-off, where sin(phase) = 1/Gamma
        assert tr["kind"][first_ride + 1] == K_TAKEOFF
        t_off = tr["t"][first_ride + 1]
        assert abs(math.sin(w * t_off) - 1.0 / gam) < 1e-12
        assert math.cos(w * t_off) > 0
        assert led.takeoffs >= 1
    else:
        # Gamma < 1: once riding it rides for good (the floor never pulls away)
        assert led.takeoffs == 0
        assert sim.sample().riding[0]
        s = sim.sample()
        assert abs(s.x[0, 2] - (R + s.floor_z)) < 1e-12
        assert abs(s.v[0, 2] - s.floor_v) < 1e-12
    assert abs(led.residual) <= 1e-12 * led.flowed

"""The contact law against Hertz theory, the restitution the docstring states, and the
rigid-body Coulomb result (issue 2, "What it must show")."""
import math

import numpy as np
import pytest

import softdem
from softdem import contact
from conftest import GLASS, PAPER, open_box, two_spheres


def run_collision(scene, state, dt, t_max):
    """Step one dt at a time; return (contact start, end, max overlap, v before, v after)
    for particles 0 and 1 (or particle 0 and the floor when there is one particle)."""
    sim = softdem.Simulation(scene, state, softdem.Options(dt=dt))
    r = scene.radius
    def gap(s):
        if s.x.shape[0] == 1:
            return s.x[0, 2] - s.floor_z - r[0]
        return np.linalg.norm(s.x[1] - s.x[0]) - r[0] - r[1]
    s = sim.sample()
    v0 = s.v.copy()
    g_prev, t_prev = gap(s), s.t
    t_start = t_end = None
    amax = 0.0
    while sim.t < t_max:
        sim.advance_to(sim.t + dt)
        s = sim.sample()
        g = gap(s)
        if t_start is None and g < 0:
            t_start = t_prev + dt * g_prev / (g_prev - g)
        if t_start is not None:
            amax = max(amax, -g)
            if g >= 0:
                t_end = t_prev + dt * g_prev / (g_prev - g)
                break
        g_prev, t_prev = g, s.t
    assert t_end is not None, "contact did not end"
    return t_start, t_end, amax, v0, s.v.copy(), s.w.copy(), sim


@pytest.mark.parametrize("mat, rho, R", [(PAPER, 1000.0, 0.006), (GLASS, 2800.0, 0.010)],
                         ids=["paper", "glass"])
@pytest.mark.parametrize("v", [0.01, 0.1, 1.0])
def test_hertz_elastic_head_on(mat, rho, R, v):
    m = softdem.Material(**mat, restitution=1.0, friction=0.0)
    scene, state = two_spheres(m, R, rho, v)
    mass = 4 / 3 * math.pi * rho * R ** 3
    ms, rs = mass / 2, R / 2
    es = m.youngs_modulus / (2 * (1 - m.poisson_ratio ** 2))
    tc = contact.hertz_contact_time(ms, rs, es, v)
    am = contact.hertz_max_overlap(ms, rs, es, v)
    dt = tc / 2000
    t0, t1, amax, vb, va, _, _ = run_collision(scene, state, dt, 3 * tc)
    # Hertz theory is exact for this law; 2000 steps per contact leave ~1e-6 relative error,
    # far inside the 1%: the tolerance tests the law, not the resolution
    assert (t1 - t0) == pytest.approx(tc, rel=1e-2)
    assert amax == pytest.approx(am, rel=1e-2)
    # e = 1: no damping, Verlet's energy error vanishes after the contact
    vrel_b = vb[1, 0] - vb[0, 0]
    vrel_a = va[1, 0] - va[0, 0]
    assert -vrel_a == pytest.approx(vrel_b, rel=1e-4)


@pytest.mark.parametrize("e", [0.1, 0.25, 0.5, 0.9])
@pytest.mark.parametrize("clamp", [False, True], ids=["tensile", "clamped"])
def test_restitution_particle_particle(e, clamp):
    m = softdem.Material(**PAPER, restitution=e, friction=0.0)
    v = 0.1
    scene, state = two_spheres(m, 0.006, 1000.0, v)
    mass = 4 / 3 * math.pi * 1000.0 * 0.006 ** 3
    tc = contact.hertz_contact_time(mass / 2, 0.003, m.youngs_modulus / (2 * (1 - 0.25 ** 2)), v)
    dt = tc / 1000
    sim = softdem.Simulation(scene, state, softdem.Options(dt=dt, normal_clamp=clamp))
    sim.advance_to(4 * tc)
    s = sim.sample()
    e_meas = (s.v[1, 0] - s.v[0, 0]) / v
    # the docstring: unclamped gives exactly e; clamped gives model_restitution(e, True)
    # (table in softdem.contact); 1% is the tolerance, the half-step damping
    # velocity costs ~0.1% at 1000 steps per contact
    expected = contact.model_restitution(e, clamped=clamp)
    assert e_meas == pytest.approx(expected, rel=1e-2)
    if not clamp:
        assert expected == pytest.approx(e, rel=1e-6)


def test_docstring_table_of_clamped_restitution():
    for e, val in [(0.1, 0.2527), (0.25, 0.3608), (0.5, 0.5503), (0.9, 0.9020)]:
        assert contact.model_restitution(e, clamped=True) == pytest.approx(val, abs=1e-4)


def floor_scene(e_floor, mu_floor, R=0.006, rho=1000.0):
    pm = softdem.Material(**PAPER, restitution=0.5, friction=0.5)
    fm = softdem.Material(**PAPER, restitution=e_floor, friction=mu_floor)
    return softdem.Scene(radius=[R], density=rho, material=pm, gravity=0.0,
                         box=softdem.Box(0.1, 0.1, 0.1, periodic=(True, True, False)),
                         floor=softdem.Floor(0.0, 0.0, material=fm))


@pytest.mark.parametrize("e", [0.1, 0.25, 0.5, 0.9])
def test_restitution_particle_floor(e):
    scene = floor_scene(e, 0.0)
    v = 0.1
    st = softdem.State.from_arrays(scene, [[0.05, 0.05, 0.006 + 1e-7]], [[0, 0, -v]])
    mass = scene.mass[0]
    es = 1 / (2 * (1 - 0.25 ** 2) / 1e8)
    tc = contact.hertz_contact_time(mass, 0.006, es, v)   # R* = R, m* = m at a wall
    sim = softdem.Simulation(scene, st, softdem.Options(dt=tc / 1000))
    sim.advance_to(4 * tc)
    # tensile (default) contact: exactly e, as for the pair (same dimensionless motion)
    assert sim.sample().v[0, 2] / v == pytest.approx(e, rel=1e-2)


@pytest.mark.parametrize("e", [1.0, 0.9, 0.5])
def test_oblique_sliding_impact_on_floor(e):
    mu = 0.2
    scene = floor_scene(e, mu)
    vn, vt = 0.1, 0.5
    st = softdem.State.from_arrays(scene, [[0.05, 0.05, 0.006 + 1e-7]], [[vt, 0, -vn]])
    es = 1 / (2 * (1 - 0.25 ** 2) / 1e8)
    tc = contact.hertz_contact_time(scene.mass[0], 0.006, es, vn)
    sim = softdem.Simulation(scene, st, softdem.Options(dt=tc / 1000))
    sim.advance_to(4 * tc)
    s = sim.sample()
    # gross sliding: the tangential impulse is mu times the compressive normal impulse,
    # i.e. mu (1 + e) m v_n times compressive_impulse_ratio(e) (1 at e = 1, 1.0011 at
    # 0.9, 1.034 at 0.5: friction needs compression, see softdem.contact)
    dvt = mu * (1 + e) * vn * contact.compressive_impulse_ratio(e)
    assert vt - s.v[0, 0] == pytest.approx(dvt, rel=1e-2)
    assert s.w[0, 1] == pytest.approx(5 * dvt / (2 * 0.006), rel=1e-2)
    # still sliding at the end (the premise of the rigid-body result)
    assert s.v[0, 0] - 0.006 * s.w[0, 1] > 0.1 * vt
    if e >= 0.9:
        # the rigid-body Coulomb result itself within 1% (the statement)
        assert vt - s.v[0, 0] == pytest.approx(mu * (1 + e) * vn, rel=1e-2)

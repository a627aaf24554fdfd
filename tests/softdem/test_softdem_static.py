"""Static loads: a sphere resting on the vibrating floor, a column at rest."""
import math

import numpy as np
import pytest

import softdem
from softdem import contact
from conftest import PAPER


def resting_scene(A, f, n=1, mu=0.0):
    pm = softdem.Material(**PAPER, restitution=0.3, friction=mu)
    fm = softdem.Material(**PAPER, restitution=0.3, friction=mu)
    return softdem.Scene(radius=np.full(n, 0.006), density=1000.0, material=pm, gravity=9.81,
                         box=softdem.Box(0.04, 0.04, 0.3, periodic=(True, True, False)),
                         floor=softdem.Floor(A, f, material=fm))


def test_sphere_resting_on_vibrating_floor_quasi_static_overlap():
    A, f = 0.001, 10.0                       # Gamma = 0.40 < 1
    sc = resting_scene(A, f)
    m = sc.mass[0]
    es = 1 / (2 * (1 - 0.25 ** 2) / 1e8)
    a_static = contact.static_overlap(m * 9.81, 0.006, es)
    fl = sc.floor
    st = softdem.State.from_arrays(sc, [[0.02, 0.02, 0.006 - a_static]],
                                   [[0, 0, float(fl.velocity(0.0))]])
    sim = softdem.Simulation(sc, st)
    alphas, qs = [], []
    while sim.t < 0.3:
        sim.advance_to(sim.t + 5e-4)
        s = sim.sample()
        alpha = 0.006 - (s.x[0, 2] - s.floor_z)
        # quasi-static Hertz overlap under the weight plus the floor's inertial load
        acc = -fl.omega ** 2 * fl.position(s.t)
        qs.append(contact.static_overlap(m * (9.81 + acc), 0.006, es))
        alphas.append(alpha)
    alphas, qs = np.array(alphas), np.array(qs)
    assert np.all(alphas > 0)               # never leaves the floor at Gamma < 1
    # the contact's own frequency (~500 Hz) is far above the drive: quasi-static to
    # (f / f_contact)^2 ~ 4e-4, plus the damped start-up ringing; 1% is the bound
    np.testing.assert_allclose(alphas[20:], qs[20:], rtol=1e-2)
    # and the mean overlap is the static Hertz overlap to within the drive's 2nd-order
    # modulation ((2/3)(-1/3)/2 Gamma^2 ~ 2%): check the no-drive case exactly below
    sc0 = resting_scene(0.0, 0.0)
    sim0 = softdem.Simulation(sc0, softdem.State.from_arrays(sc0, [[0.02, 0.02, 0.006]]))
    sim0.advance_to(0.2)
    a0 = 0.006 - sim0.sample().x[0, 2]
    assert a0 == pytest.approx(a_static, rel=1e-3)


@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_column_at_rest_floor_force_equals_weight(mu):
    n = 6
    sc = resting_scene(0.0, 0.0, n=n, mu=mu)
    x = [[0.02, 0.02, 0.006 + 0.0121 * k] for k in range(n)]
    sim = softdem.Simulation(sc, softdem.State.from_arrays(sc, x))
    sim.advance_to(0.3)
    W = sc.mass.sum() * 9.81
    # at rest the floor carries the whole column; the ringing left by the drop into
    # place has decayed (e = 0.3) far below the 0.1%
    assert sim.floor_force == pytest.approx(W, rel=1e-3)
    L = sim.ledger
    assert L.kinetic_translational < 1e-9 * W * 0.1

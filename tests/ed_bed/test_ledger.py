"""The ledger closes to round-off (hypothesis): work in = dissipated + change of what is held."""
import math

import numpy as np
from hypothesis import given, settings, strategies as st

import ed_bed


def grid_positions(n, lx, r, z0, rng):
    per_row = int(lx // (2.2 * r))
    x = []
    for k in range(n):
        i, j, l = k % per_row, (k // per_row) % per_row, k // per_row ** 2
        x.append([(i + 0.5) * lx / per_row, (j + 0.5) * lx / per_row, z0 + l * 2.3 * r])
    x = np.array(x)
    x[:, :2] += rng.uniform(-0.05, 0.05, size=(n, 2)) * r
    return x


@settings(deadline=None, max_examples=25, derandomize=True)
@given(n=st.integers(1, 12), A=st.floats(0.0, 0.002), f=st.floats(5.0, 100.0),
       e=st.floats(0.2, 1.0), ew=st.floats(0.0, 1.0), mu=st.sampled_from([0.0, 0.0, 0.3, 1.0]),
       muw=st.sampled_from([0.0, 0.5]), lid=st.booleans(), tc=st.sampled_from([None, 0.0, 1e-3]),
       seed=st.integers(0, 1000))
def test_ledger_residual_is_round_off(n, A, f, e, ew, mu, muw, lid, tc, seed):
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.005, 0.007, n)
    lx = 0.06
    floor = ed_bed.Floor(amplitude=A, frequency=f, phase=rng.uniform(0, 6), restitution=ew,
                         friction=muw, tangential_restitution=0.3)
    scene = ed_bed.Scene(radius=r, density=rng.uniform(800, 1200, n), restitution=e, friction=mu,
                         tangential_restitution=0.2, box=ed_bed.Box(lx, lx, 0.5), floor=floor,
                         lid=0.3 if lid else None)
    x = grid_positions(n, lx, 0.007, 0.01 + A, rng)
    v = rng.uniform(-0.5, 0.5, size=(n, 3))
    w = rng.uniform(-50, 50, size=(n, 3))
    state = ed_bed.State.from_arrays(scene, x=x, v=v, w=w)
    sim = ed_bed.Simulation(scene, state, ed_bed.Options(tc=tc, storm_window=2000))
    try:
        sim.advance_to(0.3)
    except ed_bed.EventStorm:
        pass  # a storm is a valid outcome here; the books must still close where it stopped
    L = sim.ledger
    # every energy change is booked per event; what is left is the round-off of the sums
    assert abs(L.residual) <= 1e-10 * L.flowed, L
    assert L.dissipated >= 0


@settings(deadline=None, max_examples=10, derandomize=True)
@given(n=st.integers(2, 40), g=st.sampled_from([0.0, 9.81]), seed=st.integers(0, 100))
def test_elastic_scene_without_floor_conserves_energy(n, g, seed):
    rng = np.random.default_rng(seed)
    lx = 0.1
    scene = ed_bed.Scene(radius=np.full(n, 0.006), restitution=1.0,
                         box=ed_bed.Box(lx, lx, 0.5, (True, True, False)), gravity=g, floor=None)
    x = grid_positions(n, lx, 0.006, 0.2, rng)
    v = rng.uniform(-1, 1, size=(n, 3))
    sim = ed_bed.Simulation(scene, ed_bed.State.from_arrays(scene, x=x, v=v))
    sim.advance_to(0.2)
    L = sim.ledger
    assert L.dissipated == 0.0 and L.floor_work == 0.0
    # kinetic + potential conserved to round-off (relative 1e-12)
    assert abs(L.held - L.held_initial) <= 1e-12 * (abs(L.held_initial) + L.kinetic_translational)

"""The heat flux separated from the drive-locked transport (studies.experiments.breakdown.heatflux).

Constructed samples (exact to round-off): a cell moving as a whole with the drive carries
energy but no heat; the centred running mean of the local tests; and in a driven
event-driven bed the closure-free energy balance: the lab-frame energy flux through a height
(kinetic moments plus the engine's collisional booking) equals the dissipation above it.
"""
import dataclasses
import types

import numpy as np
import pytest

from studies.experiments.breakdown import heatflux as hf
from studies.experiments.breakdown import study as bd
from studies.lab.stress import StressObserver


def _sample(t, phase, x, v, booking, edges):
    n = len(x)
    return types.SimpleNamespace(t=t, phase=phase, x=np.asarray(x, float), v=np.asarray(v, float),
                                 m=np.full(n, 2.0), r=np.full(n, 0.1),
                                 stress=np.asarray(booking, float),
                                 stress_edges=np.asarray(edges, float))


def test_a_cell_moving_with_the_drive_carries_energy_but_no_heat():
    # four particles in one bin move with U_z(phase) plus peculiar velocities +-a x, +-b z
    # (sum |c|^2 c_z = 0: no kinetic heat flux), and every collision exchanges lab-frame energy
    # U . J only (heat_z increment = U_z at the interval's middle times the stress_zz
    # increment): the peculiar heat flux is zero to round-off, and the lab flux is the
    # kinetic (1/2) m |u|^2 u_z plus the booked heat, computed here by hand
    edges, nph = [0.0, 1.0], 4
    U = np.array([1.0, -0.5, -1.5, 0.75])          # U_z per phase bin
    a, b = 0.3, 0.7
    c = np.array([[a, 0, 0], [-a, 0, 0], [0, 0, b], [0, 0, -b]])
    x = [[0.1, 0.1, 0.5]] * 4
    sobs = StressObserver(edges, 1.0, n_phase=nph, block_samples=4, n_blocks=2)
    bobs = hf.PhaseBookingObserver(edges, 1.0, n_phase=nph, block_samples=4, n_blocks=2)
    booking = np.zeros((3, 1))
    rng = np.random.default_rng(4)
    J_kin, heat, n_s = 0.0, 0.0, 0
    T_end = 16
    for k in range(T_end + 1):
        p = k % nph
        v = c + np.array([0.0, 0.0, U[p]])
        s = _sample(0.25 * k, (p + 0.5) / nph, x, v, booking.copy(), edges)
        sobs.observe(s)
        bobs.observe(s)
        J_kin += 0.5 * 2.0 * np.sum((v * v).sum(1) * v[:, 2])
        n_s += 1
        if k < T_end:
            zz = rng.uniform(0.5, 2.0)
            um = 0.5 * (U[p] + U[(p + 1) % nph])
            booking[0, 0] += zz
            booking[1, 0] += 0.3 * zz
            booking[2, 0] += um * zz
            heat += um * zz
    out = hf.heat_flux_columns(sobs, bobs, groups=2)
    assert abs(out["q_z_pec"][0]) < 1e-12 * abs(out["J_z_lab"][0])
    expect = J_kin / n_s + heat / (0.25 * T_end)
    assert out["J_z_lab"][0] == pytest.approx(expect, rel=1e-12)
    np.testing.assert_allclose(out["q_z_drive"], out["J_z_lab"], rtol=1e-12)


def test_booking_observer_checks_its_input_and_round_trips():
    obs = hf.PhaseBookingObserver([0.0, 1.0, 2.0], 1.0, n_phase=2, block_samples=2)
    with pytest.raises(ValueError, match="stress_edges"):
        obs.observe(types.SimpleNamespace(t=0.0, phase=0.1, stress=None))
    with pytest.raises(ValueError, match="stress_edges"):
        obs.observe(types.SimpleNamespace(t=0.0, phase=0.1, stress=np.zeros((3, 1)),
                                          stress_edges=np.array([0.0, 1.0])))
    rng = np.random.default_rng(0)
    cum = np.zeros((3, 2))
    for k in range(7):
        cum += rng.uniform(size=(3, 2))
        obs.observe(types.SimpleNamespace(t=0.1 * k, phase=(k % 2 + 0.5) / 2, stress=cum.copy(),
                                          stress_edges=np.array([0.0, 1.0, 2.0])))
    again = hf.PhaseBookingObserver([0.0, 1.0, 2.0], 1.0, n_phase=2, block_samples=2)
    again.load_state_dict({k: np.asarray(v) for k, v in obs.state_dict().items()})
    for x, y in zip(again.blocks(), obs.blocks()):
        np.testing.assert_array_equal(x, y)
    # the increments add up to the booking since the first sample, over the whole span
    rng = np.random.default_rng(0)
    first = rng.uniform(size=(3, 2))
    blocks, span = obs.blocks()
    np.testing.assert_allclose(blocks.sum(0).sum(0), cum - first, rtol=1e-12)
    assert span.sum() == pytest.approx(0.6, rel=1e-12)


@pytest.mark.parametrize("w", [3, 4, 5])
def test_running_mean_is_centred(w):
    # the running mean of a linear profile is the profile itself away from the ends, for odd
    # and even windows (an even-length 'same' convolution would shift it by half a bin)
    z = np.arange(30.0)
    y = 2.0 + 0.5 * z
    s = bd._smooth(y, w)
    np.testing.assert_allclose(s[w:-w], y[w:-w], rtol=1e-13)
    assert bd._window(w).sum() == pytest.approx(1.0, rel=1e-15)


def test_driven_bed_energy_flux_equals_the_dissipation_above():
    # steady state, closure-free: the lab-frame energy flux through each height above the
    # floor's reach (kinetic moments sampled 8 times a period plus the engine's booking of
    # every collision's energy exchange) equals the dissipation booked above it; 2 layers of
    # e = 0.9 at 1 mm / 50 Hz, 4 s: within 6% in relative L2 (the groups' SE of J is ~2-3%
    # per bin, the one-diameter running mean's curvature bias ~1%)
    st = dataclasses.replace(bd.QUICK_STATISTICS, transient=1.0, min_duration=4.0,
                             max_duration=4.0, wall_cap=60.0, groups_min=4, groups_target=4,
                             max_groups=8)
    c = bd.case_config(0.9, 2.0, "A1mm_f50", "ed_bed", st, tc=1e-6)
    prof = bd.measure_case(c)
    assert prof.attrs["status"] == "FINISHED" and prof.attrs["tc"] == 1e-6
    rows = bd.case_rows(c, prof, n_boot=0)
    assert rows[0]["J_balance"] < 0.06, rows[0]["J_balance"]
    # the drive-locked transport is real: a measurable share of the lab flux
    assert rows[0]["drive_share"] > 0.02

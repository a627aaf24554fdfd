"""The driver: sampling times, checkpoint and resume, Ctrl-C, wall-time bound."""
import signal

import numpy as np
import pytest

from studies.driver import RunStatus, run
from studies.fields import ProfileObserver

EDGES = np.linspace(0.35, 0.65, 7)


def fresh(Oscillators):
    rng = np.random.default_rng(0)
    return Oscillators(rng.normal(size=50), rng.normal(size=50))


def test_samples_at_the_requested_times_and_energy_is_conserved(oscillators):
    # samples in the half-open window [0, 1): ten of them, the run itself ends at t = 1
    res = run(fresh(oscillators), 1.0, sample_interval=0.1, progress=False)
    assert res.success and res.samples == 10 and res.t_end == pytest.approx(1.0, abs=1e-3)
    np.testing.assert_allclose(res.ledger["t"], np.arange(10) * 0.1, atol=1e-3)
    # the rotation map is exactly energy conserving up to round-off
    assert np.ptp(res.ledger["held"]) < 1e-12 * res.ledger["held"].iloc[0]


def test_resumed_run_equals_uninterrupted(tmp_path, oscillators):
    full_obs = ProfileObserver(EDGES, 0.0064, n_phase=2, block_samples=3)
    full = run(fresh(oscillators), 2.0, sample_interval=0.05, observers=[full_obs], progress=False)

    class Stop:
        # sends Ctrl-C once, at the 17th sample of the first run, like a user interrupting it
        n = 0

        def observe(self, s):
            Stop.n += 1
            if Stop.n == 17:
                signal.raise_signal(signal.SIGINT)

        def state_dict(self):
            return {}

        def load_state_dict(self, d):
            pass

    part_obs = ProfileObserver(EDGES, 0.0064, n_phase=2, block_samples=3)
    part = run(fresh(oscillators), 2.0, sample_interval=0.05, observers=[part_obs, Stop()],
               checkpoint=tmp_path / "ck", progress=False)
    assert part.status == RunStatus.INTERRUPTED
    # the interrupt takes effect at the end of the sample it arrived in; all of it is kept
    assert part_obs.n_samples == 17 and part.samples == 17
    resumed_obs = ProfileObserver(EDGES, 0.0064, n_phase=2, block_samples=3)
    resumed = run(fresh(oscillators), 2.0, sample_interval=0.05, observers=[resumed_obs, Stop()],
                  checkpoint=tmp_path / "ck", progress=False)
    assert resumed.success
    np.testing.assert_array_equal(resumed.simulation.z, full.simulation.z)
    assert resumed_obs.table().equals(full_obs.table())
    assert len(resumed.ledger) == len(full.ledger)


def test_wall_limit_stops_with_status(oscillators):
    class Slow(oscillators):
        def advance_to(self, t):
            import time
            time.sleep(0.02)
            return super().advance_to(t)

    res = run(Slow([1.0], [0.0]), 100.0, sample_interval=0.01, wall_limit=0.2, progress=False)
    assert res.status == RunStatus.WALL_LIMIT and "wall-time" in res.message
    assert res.t_end < 100.0


def test_bad_arguments(oscillators):
    with pytest.raises(ValueError, match="sample_interval"):
        run(fresh(oscillators), 1.0, sample_interval=0.0)
    with pytest.raises(ValueError, match="t_end"):
        run(fresh(oscillators), -1.0, sample_interval=0.1)


def test_checkpoint_of_another_run_is_refused(tmp_path, oscillators):
    run(fresh(oscillators), 0.5, sample_interval=0.05, checkpoint=tmp_path / "ck", progress=False)
    with pytest.raises(ValueError, match="another run"):
        run(fresh(oscillators), 0.5, sample_interval=0.1, checkpoint=tmp_path / "ck", progress=False)

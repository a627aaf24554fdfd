"""The reduced stability matrix: every case runs or stops with a named exception, in bounded time."""
import numpy as np
import pytest

from studies.stability import matrix, stability


@pytest.mark.validate
def test_reduced_matrix_has_only_named_outcomes(tmp_path):
    t = stability(full=False, t_sim=0.1, wall_bound=20.0, out=tmp_path, progress=False)
    assert len(t) == 2 * len(matrix(False))
    named = {"ran", "OverlapError", "NonFiniteError", "EnergyGrowthError", "EventStormError",
             "NeighbourOverflowError", "CalendarOverflowError", "InelasticCollapseError"}
    assert set(t["outcome"]) <= named | {o for o in t["outcome"] if o.endswith("Error")}
    assert "wall-time bound" not in set(t["outcome"]) and "worker crashed" not in set(t["outcome"])
    ran = t[t["outcome"] == "ran"]
    assert len(ran) >= len(t) // 2  # most extreme scenes run; the rest stop with a diagnosis
    assert np.all(np.isfinite(ran[["ledger_residual_rel", "max_overlap", "wall"]].to_numpy()))
    # ledger: round-off in ed_bed; the integrator's O(dt^2) error in softdem (below 1%)
    ed = ran[ran.engine == "ed_bed"]
    assert np.all(np.abs(ed["ledger_residual_rel"]) < 1e-10)
    assert np.all(np.abs(ran[ran.engine == "softdem"]["ledger_residual_rel"]) < 1e-2)
    # hard spheres never overlap
    assert np.all(ed["max_overlap"] < 1e-9)
    failed = t[t["outcome"] != "ran"]
    assert all(isinstance(m, str) and " t = " in m for m in failed["message"])

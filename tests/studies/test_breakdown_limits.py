"""The hard-sphere limits (studies.experiments.breakdown.limits): the t_c and stiffness ladders
on a tiny bed, and the exact parts of their comparison."""
import dataclasses

import numpy as np
import pandas as pd
import pytest

from studies.experiments.breakdown import limits as lm
from studies.experiments.breakdown import study as bd


def _profile(n, T, T_se, n_se, groups=None):
    p = pd.DataFrame({"z": np.arange(len(n)) * 0.003, "n_density": n, "T": T, "T_se": T_se,
                      "n_se": n_se})
    p.attrs.update({"_area": 2.0, "bin_width": 0.5, "groups": groups or {}})
    return p


def test_profile_difference_and_its_noise_floor_are_exact():
    # other = 1.1 ref on the bins above 5% of the maximum n: difference exactly 0.1; noise
    # floor sqrt(se_a^2 + se_b^2) summed over those bins over |ref| = sqrt(2) se / T here
    n = np.array([0.0, 10.0, 20.0, 5.0, 0.5])          # the last bin is below 5% of 20 (1.0)
    T = np.array([np.nan, 2.0, 2.0, 2.0, 7.0])
    ref = _profile(n, T, np.full(5, 0.1), np.full(5, 1.0))
    oth = _profile(n, 1.1 * T, np.full(5, 0.1), np.full(5, 1.0))
    d, noise = lm.profile_difference(ref, oth, "T")
    assert d == pytest.approx(0.1, rel=1e-12)
    assert noise == pytest.approx(np.sqrt(2) * 0.1 / 2.0, rel=1e-12)
    # n: se of the number density is n_se / (area bin_width) = 1.0
    d, noise = lm.profile_difference(ref, ref, "n_density")
    assert d == 0.0
    assert noise == pytest.approx(np.sqrt(2 * 3) * 1.0 / np.sqrt(10 ** 2 + 20 ** 2 + 5 ** 2),
                                  rel=1e-12)


def test_bed_temperature_is_the_number_weighted_mean_with_the_groups_se():
    n, T = np.array([1.0, 3.0]), np.array([2.0, 4.0])
    groups = {"n": [[1.0, 3.0], [1.0, 1.0], [2.0, 2.0]], "T": [[2.0, 4.0], [1.0, 3.0], [5.0, 5.0]]}
    T_bed, se = lm.bed_temperature(_profile(n, T, n, n, groups))
    assert T_bed == pytest.approx(14.0 / 4.0, rel=1e-15)
    per = np.array([14 / 4, 2.0, 5.0])
    assert se == pytest.approx(per.std(ddof=1) / np.sqrt(3), rel=1e-12)


def test_dem_step_is_the_default_at_the_papers_stiffness_and_follows_the_contact_time():
    import softdem
    bed = bd.map_bed(0.9, 1.0, "A1mm_f50")
    sim = softdem.Simulation(*bed.gas_state("softdem"))
    assert bd._dem_time_step(bed) == pytest.approx(sim.dt_bound, rel=1e-12)
    stiff = bd.map_bed(0.9, 1.0, "A1mm_f50", youngs_modulus=1e10)
    assert stiff.shear_modulus == 1e10
    # t_H ~ E^(-2/5) (Hertz): 100 times stiffer, 10^(-0.8) times the step
    assert bd._dem_time_step(stiff) / bd._dem_time_step(bed) == pytest.approx(10 ** -0.8, rel=1e-12)


def test_configs_reject_bad_ladder_values():
    with pytest.raises(ValueError, match="tc"):
        bd.case_config(0.9, 1.0, "A1mm_f50", tc=0.0)
    with pytest.raises(ValueError, match="youngs_modulus"):
        bd.case_config(0.9, 1.0, "A1mm_f50", "softdem", youngs_modulus=-1.0)
    # no ladder value: the map's configuration as before (its cached cases stay valid)
    c = bd.case_config(0.9, 1.0, "A1mm_f50")
    assert "tc" not in c and "youngs_modulus" not in c


TINY = dataclasses.replace(lm.LIMITS_STATISTICS, transient=0.2, min_duration=0.6,
                           max_duration=0.6, wall_cap=30.0, groups_min=2, groups_target=2,
                           max_groups=4)


def test_ladders_on_a_tiny_bed(tmp_path):
    # half a layer (22 spheres), two t_c and two moduli: every ED run uses the t_c asked for
    # (no fall-back), the DEM's steps follow E^(-2/5), and a DEM run's nu t_H is ED's nu times
    # the Hertz time, so it falls exactly as E^(-2/5) between the moduli (same ED reference)
    cases, diffs = lm.limits(points=((0.9, 0.5),), tcs=(1e-5, 1e-6), moduli=(1e8, 1e9),
                             stats=TINY, out=tmp_path, max_workers=0, progress=False, n_boot=0)
    ed = cases[cases["engine"] == "ed_bed"]
    assert sorted(ed["tc"]) == [1e-6, 1e-5]
    assert (ed["status"] == "FINISHED").all() and ((ed["tc_fraction"] >= 0) & (ed["tc_fraction"] <= 1)).all()
    dem = cases[cases["engine"] == "softdem"].sort_values("youngs_modulus")
    assert dem["dt"].iloc[1] / dem["dt"].iloc[0] == pytest.approx(10 ** -0.4, rel=1e-12)
    assert np.isfinite(cases["T_bed"]).all() and (cases["T_bed_se"] > 0).all()
    assert list(diffs["compare"]) == ["ed t_c", "dem vs ed", "dem vs ed", "dem E"]
    vs = diffs[diffs["compare"] == "dem vs ed"]
    assert vs["nu_tcontact"].iloc[1] / vs["nu_tcontact"].iloc[0] == pytest.approx(10 ** -0.4, rel=1e-9)
    assert (diffs[["diff_T", "noise_T", "diff_n", "noise_n"]] >= 0).all().all()
    assert (tmp_path / "limits_cases.csv").exists() and (tmp_path / "limits_differences.csv").exists()
    # resumable: a second call reads every case from the cache (identical numbers)
    again, _ = lm.limits(points=((0.9, 0.5),), tcs=(1e-5, 1e-6), moduli=(1e8, 1e9), stats=TINY,
                         out=tmp_path, max_workers=0, progress=False, n_boot=0, only_cached=True)
    np.testing.assert_array_equal(again["T_bed"].to_numpy(), cases["T_bed"].to_numpy())


def test_limits_command_answers_help(capsys):
    from studies.__main__ import main
    with pytest.raises(SystemExit) as exc:
        main(["breakdown", "limits", "--help"])
    assert exc.value.code == 0 and "t_c" in capsys.readouterr().out


def test_dense_groups_counts_the_groups_holding_a_cluster():
    # bins of d / 4; one group with a slab of eta = 0.65 three diameters thick holding most
    # spheres, two dilute (eta = 0.1): the cluster is present in 1 of 3 groups
    bed = bd.map_bed(0.9, 8.0, "A1mm_f50")
    vol = np.pi * bed.diameter ** 3 / 6
    n_dense = np.r_[np.full(8, 0.1), np.full(12, 0.65), np.full(8, 0.1)] / vol
    n_dilute = np.full(28, 0.1) / vol
    prof = pd.DataFrame({"z": np.arange(28) * bed.diameter / 4})
    prof.attrs.update({"bin_width": bed.diameter / 4,
                       "groups": {"n": [n_dense.tolist(), n_dilute.tolist(), n_dilute.tolist()]}})
    assert lm.dense_groups(prof, bed) == pytest.approx(1 / 3, rel=1e-12)

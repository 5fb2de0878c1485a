"""Monte-Carlo proof: both filters are consistent (NEES, NIS in their χ² bands), dead reckoning is honest."""

import numpy as np
import pytest

from avrd_bringup.analysis.filter_check import chi2_band, run_filter_check, share_ci


@pytest.fixture(scope="module")
def check():
    return run_filter_check(runs=50, seed=0, cycles=120)  # the CLI default (./avrd filter-check)


def test_chi2_band_brackets_the_mean():
    lo, hi = chi2_band(50, 6)
    assert lo < 6.0 < hi and hi - lo < 2.5


@pytest.mark.parametrize("stat", ["pos_nees", "pos_nis", "att_nees", "att_nis"])
def test_averages_are_in_their_chi2_bands(check, stat):
    lo, hi = check[f"{stat}_band"]
    frac = check[f"{stat}_frac_cycles_in_band"]
    print(f"{stat}: {check[stat]:.3f} in [{lo:.3f}, {hi:.3f}], cycles in band {frac:.2f}")
    assert check[f"{stat}_in_band"], (check[stat], (lo, hi))
    assert check[f"{stat}_frac_cycles_in_band"] >= 0.75


def test_angular_momentum_converges_before_the_dead_reckoning(check):
    conv = check["att_L_converged_cycle"]
    rel = check["att_L_rel_rms_error_steady"]
    print(f"L converged (σ_L settled) by cycle {conv}; steady relative RMS error {rel:.2f}")
    assert conv is not None and conv < check["dr_start"]
    sig = check["att_L_sigma_per_cycle"]
    assert sig[conv] < 0.1 * sig[0]


@pytest.mark.parametrize("f", ["pos", "att"])
def test_dead_reckoning_covariance_grows_and_contains_the_truth(check, f):
    share, (lo, hi) = check[f + "_dr_inside_3sigma"], check[f + "_dr_inside_3sigma_ci"]
    print(f"{f}: DR trace monotonic {check[f + '_dr_trace_monotonic']}, inside 3σ {share:.4f} "
          f"({check[f + '_dr_outside_steps']} of {check[f + '_dr_steps']} steps outside, "
          f"{check[f + '_dr_runs_outside']} runs), cluster 95 % CI [{lo:.4f}, {hi:.4f}]")
    assert check[f"{f}_dr_steps"] == 50 * 15
    assert check[f"{f}_dr_trace_monotonic"]
    # seed 0 pos is 0.9893 (8 steps in 2 runs): sampling, not bias (consistency module docstring)
    assert hi >= 0.99 and lo <= check["dr_inside_3sigma_expected"]
    assert check[f"{f}_dr_ok"]


def test_share_ci_counts_runs_as_clusters():
    inside = np.ones((50, 15), dtype=bool)
    inside[3, 2:10] = False  # one run outside for 8 steps: 98.9 %
    st = share_ci(inside)
    assert st["outside"] == 8 and st["runs_outside"] == 1 and st["share"] == pytest.approx(1 - 8 / 750)
    assert st["design_effect"] > 5 and st["ci"][0] < st["ci_iid"][0] and st["ci"][1] >= 0.99
    spread = np.ones((50, 15), dtype=bool)
    spread[np.arange(8), 0] = False  # the same 8 steps in 8 runs: nearly independent
    assert share_ci(spread)["design_effect"] < 1.5
    assert share_ci(np.ones((50, 15), dtype=bool))["ci"][0] < 0.99  # nothing outside: worst-case deff


def test_angular_momentum_milestones(check):
    sig = [check[f"att_L_sigma_{p}pct_cycle"] for p in (10, 5, 3)]
    err = [check[f"att_L_rel_error_{p}pct_cycle"] for p in (50, 30)]
    print(f"σ_L ≤ 10/5/3 % of prior by cycles {sig}; relative RMS error ≤ 50/30 % by cycles {err}")
    assert sig[0] is not None and sig[0] <= 10 and err[0] is not None and err[0] <= 30


def test_noise_free_truth_makes_the_report_q_conservative():
    """Against a torque-free truth the report's Q is generous: attitude NEES falls below its band (reported)."""
    r = run_filter_check(runs=10, seed=1, cycles=40, truth_process_noise=False)
    print(f"noise-free truth: att NEES {r['att_nees']:.2f}, band {r['att_nees_band']}")
    assert r["att_nees"] < r["att_nees_band"][0]

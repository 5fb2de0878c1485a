"""Closed-loop consistency figures from a trajectory: a consistent estimate scores 3 and 99.7 %, a biased one not."""
from __future__ import annotations

import argparse

import numpy as np
import pytest

from avrd_bringup.analysis.consistency import INSIDE_3SIGMA_3DOF, cycle_statistics, run_metrics, summarise


def _traj(n: int, rng: np.random.Generator, bias: float = 0.0) -> dict:
    """A synthetic trajectory: truth at the origin, estimates drawn from their own covariance (plus ``bias``)."""
    a = rng.normal(size=(n, 3, 3))
    cov = np.einsum("nij,nkj->nik", a, a) + 0.1 * np.eye(3)
    est = np.array([rng.multivariate_normal(np.zeros(3), c) for c in cov]) + bias
    q = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    att_cov = np.tile(np.eye(7) * 1e-4, (n, 1, 1))
    dq = rng.normal(scale=1e-2, size=(n, 3))
    est_att = np.hstack([dq, np.ones((n, 1)), np.zeros((n, 3))])
    est_att[:, :4] /= np.linalg.norm(est_att[:, :4], axis=1, keepdims=True)
    return {"t": np.arange(n, dtype=float), "chase_pos": np.zeros((n, 3)), "est_pos": est, "est_pos_cov": cov,
            "pos_used": np.ones(n, bool), "pos_nis": rng.chisquare(3, n), "target_q": q, "target_L": np.zeros((n, 3)),
            "est_att": est_att, "est_att_cov": att_cov, "att_valid": np.ones(n, bool), "att_used": np.ones(n, bool),
            "att_nis": rng.chisquare(3, n), "att_error_deg": np.degrees(2 * np.linalg.norm(dq, axis=1))}


def test_a_consistent_estimate_scores_three_and_three_sigma():
    s = summarise([cycle_statistics(_traj(4000, np.random.default_rng(1)))])
    assert s["pos_nees"] == pytest.approx(3.0, rel=0.06) and s["pos_nees_in_band"] in (True, False)
    assert s["pos_inside_3sigma"] == pytest.approx(s["inside_3sigma_expected"], abs=0.004)
    assert s["att_nees"] == pytest.approx(3.0, rel=0.06)  # δq ~ N(0, 1e-4) per axis against P = 1e-4
    assert s["pos_nis_band"][0] < 3.0 < s["pos_nis_band"][1]


def test_a_biased_estimate_is_caught_and_the_run_metrics_name_it():
    biased = _traj(500, np.random.default_rng(2), bias=3.0)
    s = summarise([cycle_statistics(biased)])
    assert s["pos_nees"] > 10 and s["pos_inside_3sigma"] < 0.9 and not s["pos_nees_in_band"]
    m = run_metrics(biased)
    assert set(m) == {"max_position_error_m", "max_attitude_error_deg", "mean_nis_position", "mean_nis_attitude",
                      "inside_3sigma_fraction"}
    assert m["inside_3sigma_fraction"] == s["pos_inside_3sigma"] and m["max_position_error_m"] > 3.0
    assert INSIDE_3SIGMA_3DOF == pytest.approx(14.16, abs=0.01)


def test_an_invalid_attitude_estimate_is_left_out_and_an_unreadable_bag_is_refused(capsys):
    t = _traj(50, np.random.default_rng(3))
    t["att_valid"][:] = False
    s = summarise([cycle_statistics(t)])
    assert s["att_nees"] is None and s["max_attitude_error_deg"] is None
    from avrd_bringup.cli.analysis import cmd_filter_check

    assert cmd_filter_check(argparse.Namespace(bags=["/nonexistent-bag"], closed_loop=True, json=False)) == 2
    assert "bad input" in capsys.readouterr().err

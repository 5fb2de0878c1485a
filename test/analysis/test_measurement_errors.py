"""A small Table IV-1 run: structure, and the broadcast camera beating the 128-line camera at 100 m."""
from __future__ import annotations

import math

import pytest

from avrd_bringup.analysis.measurement_errors import PAPER, measure_errors

KEYS = {"range_m", "x_sigma_m", "yz_sigma_m", "attitude_sigma_deg", "valid_fraction",
        "paper_x_sigma_m", "paper_yz_sigma_m", "paper_attitude_sigma_deg"}


def test_small_run_structure_and_profiles():
    rows = {cam: measure_errors(cam, trials=25, seed=1, ranges=(25, 100)) for cam in ("broadcast", "line128")}
    for cam_rows in rows.values():
        assert [r["range_m"] for r in cam_rows] == [25.0, 100.0]
        for r in cam_rows:
            assert KEYS <= set(r)
            assert r["valid_fraction"] > 0.7
            assert all(math.isfinite(r[k]) for k in KEYS)
            assert r["paper_x_sigma_m"] == PAPER[int(r["range_m"])][0]
    b100, l100 = rows["broadcast"][1], rows["line128"][1]
    assert b100["x_sigma_m"] < l100["x_sigma_m"]
    assert b100["yz_sigma_m"] < l100["yz_sigma_m"]
    for r in rows["broadcast"]:  # the Phase 3 camera at or below the paper
        assert r["x_sigma_m"] <= r["paper_x_sigma_m"]
        assert r["yz_sigma_m"] <= r["paper_yz_sigma_m"]


def test_bad_arguments():
    with pytest.raises(ValueError):
        measure_errors("hdtv", trials=1)
    with pytest.raises(ValueError):
        measure_errors(trials=0)

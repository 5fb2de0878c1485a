"""A small Table IV-1 run: structure, the paper sensor model near the paper, and the ideal camera below it."""
from __future__ import annotations

import math

import pytest

from avrd_bringup.analysis.measurement_errors import PAPER, measure_errors

KEYS = {"range_m", "x_sigma_m", "yz_sigma_m", "attitude_sigma_deg", "valid_fraction",
        "paper_x_sigma_m", "paper_yz_sigma_m", "paper_attitude_sigma_deg"}


def test_small_run_structure_and_profiles():
    """The ideal (modern) sensor: the broadcast camera beats the 128-line one at 100 m, and both beat the paper."""
    rows = {cam: measure_errors(cam, trials=25, seed=1, ranges=(25, 100), sensor="modern")
            for cam in ("broadcast", "line128")}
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
    for r in rows["broadcast"]:  # an ideal camera at or below the paper's
        assert r["x_sigma_m"] <= r["paper_x_sigma_m"]
        assert r["yz_sigma_m"] <= r["paper_yz_sigma_m"]


def test_the_paper_sensor_model_lands_near_table_iv_1():
    """The calibrated paper model (the default) within a factor 1.5 of the Table IV-1 entries at 25 and 100 m with
    60 trials of another seed than the calibration's (the 300-trial calibration report,
    docs/results/sensor-models/fit.md, is the tight check; at 10 m DOCK's 20° short lens sees the whole aid in only
    a fifth of the placements, too few samples for a test)."""
    for r in measure_errors("broadcast", trials=60, seed=2, ranges=(25, 100)):
        for key in ("x_sigma_m", "yz_sigma_m", "attitude_sigma_deg"):
            ratio = r[key] / r[f"paper_{key}"]
            assert 1 / 1.5 < ratio < 1.5, (r["range_m"], key, ratio)


def test_bad_arguments():
    with pytest.raises(ValueError):
        measure_errors("hdtv", trials=1)
    with pytest.raises(ValueError):
        measure_errors(trials=0)

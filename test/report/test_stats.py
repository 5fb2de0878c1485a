"""wilson_interval and summarise, checked against values computed here by other means."""
from __future__ import annotations

import math

import numpy as np
import pytest
from report_campaign import ROWS

from avrd_bringup.report import POOLED, clean_row, summarise, wilson_interval
from avrd_common.stats import Z95


def wilson_by_roots(k: int, n: int, z: float) -> tuple[float, float]:
    """The Wilson bounds as the roots of (p̂ − p)² = z² p (1 − p) / n (a different route from the code's)."""
    ph = k / n
    a, b, c = 1.0 + z * z / n, -(2.0 * ph + z * z / n), ph * ph
    lo, hi = sorted(np.roots([a, b, c]).real)
    return float(lo), float(hi)


def test_wilson_hand_computed_case():
    # by hand for k=3, n=10, z=1.96: centre = (0.3 + 0.19208)/1.38416 = 0.355508,
    # half = (1.96/1.38416)·sqrt(0.021 + 0.009604) = 0.247720  ->  [0.107788, 0.603228]
    lo, hi = wilson_interval(3, 10, z=1.96)
    assert lo == pytest.approx(0.107788, abs=2e-6)
    assert hi == pytest.approx(0.603228, abs=2e-6)


@pytest.mark.parametrize("k,n", [(1, 3), (7, 9), (13, 40), (2, 2), (0, 5)])
def test_wilson_matches_quadratic_roots(k, n):
    lo, hi = wilson_interval(k, n)
    rlo, rhi = wilson_by_roots(k, n, Z95)
    assert lo == pytest.approx(max(rlo, 0.0), abs=1e-9)
    assert hi == pytest.approx(min(rhi, 1.0), abs=1e-9)
    assert 0.0 <= lo <= k / n <= hi <= 1.0


def test_wilson_ends_and_bad_input():
    z = Z95
    assert wilson_interval(0, 8) == (0.0, pytest.approx(z * z / (8 + z * z)))
    assert wilson_interval(8, 8) == (pytest.approx(8 / (8 + z * z)), 1.0)
    assert wilson_interval(0, 0) == (0.0, 1.0)
    for k, n in [(-1, 3), (4, 3), (1.5, 3), (None, 3), ("2", 3), (True, 3)]:
        with pytest.raises(ValueError):
            wilson_interval(k, n)
    with pytest.raises(ValueError):
        wilson_interval(1, 3, z=0.0)


def _expected(rows, profile, rate, axis=None):
    """Everything the summary should say about one cell, computed directly from the raw rows."""
    cell = [r for r in rows if r["profile"] == profile and r["rate_deg_h"] == rate
            and (axis is None or r["axis"] == axis)]
    ok = [r for r in cell if r["status"] == "ok"]
    docked = [r for r in ok if r["outcome"] == "docked"]
    times = [r["sim_time_s"] for r in docked]
    fuels = [r["fuel_used_kg"] for r in docked]
    late = [r for r in ok if r["outcome"] != "docked" or r["sim_time_s"] > 280.0]
    return cell, ok, docked, times, fuels, late


def _by_key(summary):
    return {(s["profile"], s["rate_deg_h"], s["axis"]): s for s in summary}


@pytest.mark.parametrize("profile,rate", [("phase3", 1000.0), ("phase3", 2000.0), ("phase2", 1000.0),
                                          ("phase2", 2000.0)])
def test_summarise_pooled_cells(profile, rate):
    s = _by_key(summarise(ROWS))[(profile, rate, POOLED)]
    cell, ok, docked, times, fuels, late = _expected(ROWS, profile, rate)
    assert s["runs"] == len(cell) and s["completed"] == len(ok) and s["docked"] == len(docked)
    assert s["crashed"] == sum(r["outcome"] == "crashed" for r in ok)
    assert s["failed_or_timeout"] == sum(r["status"] != "ok" for r in cell)
    assert s["success_rate"] == pytest.approx(len(docked) / len(ok))
    lo, hi = wilson_by_roots(len(docked), len(ok), Z95)
    assert s["success_lo"] == pytest.approx(max(lo, 0.0), abs=1e-9)
    assert s["success_hi"] == pytest.approx(min(hi, 1.0), abs=1e-9)
    assert s["not_docked_280"] == len(late)
    assert s["not_docked_280_share"] == pytest.approx(len(late) / len(ok))
    if docked:
        assert s["time_median_s"] == pytest.approx(np.median(times))
        assert (s["time_p25_s"], s["time_p75_s"]) == pytest.approx(tuple(np.percentile(times, [25, 75])))
        assert s["fuel_median_kg"] == pytest.approx(np.median(fuels))
        assert (s["fuel_p25_kg"], s["fuel_p75_kg"]) == pytest.approx(tuple(np.percentile(fuels, [25, 75])))
        assert s["misalignment_median_deg"] == pytest.approx(np.median([r["misalignment_deg"] for r in docked]))
    else:
        assert s["time_median_s"] is None and s["fuel_median_kg"] is None and s["misalignment_median_deg"] is None
    # paper-style median: not docked within 280 s counts as infinity
    ps = sorted(r["sim_time_s"] if r not in late else math.inf for r in ok)
    want = ps[len(ps) // 2] if len(ps) % 2 else (ps[len(ps) // 2 - 1] + ps[len(ps) // 2]) / 2.0
    if math.isinf(want):
        assert math.isinf(s["paper_style_time_s"])
    else:
        assert s["paper_style_time_s"] == pytest.approx(want)


def test_summarise_known_numbers_and_per_axis():
    by = _by_key(summarise(ROWS))
    new1000 = by[("phase3", 1000.0, POOLED)]
    # the failed run is a run but not a completed one: 2 docked of 3 completed
    assert (new1000["runs"], new1000["completed"], new1000["docked"], new1000["failed"]) == (4, 3, 2, 1)
    assert new1000["time_median_s"] == pytest.approx(197.0)
    # a docking after 280 s counts as docked but not "within 280 s"
    new2000 = by[("phase3", 2000.0, POOLED)]
    assert new2000["docked"] == 2 and new2000["not_docked_280"] == 2
    assert math.isinf(new2000["paper_style_time_s"])
    pitch = by[("phase3", 1000.0, "pitch")]
    yaw = by[("phase3", 1000.0, "yaw")]
    assert (pitch["runs"], pitch["docked"], yaw["runs"], yaw["docked"], yaw["crashed"]) == (3, 2, 1, 0, 1)
    # pooled cells come first within a profile and rate; every row appears once per axis and once pooled
    keys = [(s["profile"], s["rate_deg_h"], s["axis"]) for s in summarise(ROWS)]
    assert keys[0] == ("phase2", 1000.0, POOLED) and len(keys) == len(set(keys))
    assert sum(s["runs"] for s in by.values() if s["axis"] == POOLED) == len(ROWS)
    assert sum(s["runs"] for s in by.values() if s["axis"] != POOLED) == len(ROWS)


def test_summarise_ignores_bad_rows_and_empty_input():
    assert summarise([]) == []
    bad = [{"profile": "phase3"}, {"rate_deg_h": 1000}, "not a dict", {"profile": "phase3", "rate_deg_h": "fast"},
           {"profile": "phase3", "rate_deg_h": float("nan")}]
    assert summarise(bad) == []
    assert all(clean_row(b)[0] is None and clean_row(b)[1] for b in bad)
    # an unknown status is a failure; a non-numeric time is no time
    odd = {"profile": "phase3", "rate_deg_h": 1000, "status": "weird", "outcome": "docked", "sim_time_s": "x"}
    (s,) = [x for x in summarise([odd]) if x["axis"] == POOLED]
    assert (s["runs"], s["completed"], s["failed"], s["success_rate"]) == (1, 0, 1, None)

"""The report's statistics: results rows cleaned (:func:`clean_row`) and summarised per cell (:func:`summarise`).

Choices where MCR-84-502 or the issue is unclear (all documented in the report too):

* **Counted as the report counted** (its runs stopped at 280 s): the headline success is *docked within 280 s*
  over completed runs, and the headline medians (time, fuel, misalignment, the fuel's translation/attitude split)
  are over the runs docked within 280 s; success at any time (our runs go on to the time limit) comes second.
* Success rate (any time) = docked / *completed* runs (``status == "ok"``). Failed or timed-out runs are software
  failures, not docking outcomes; they are counted separately (``failed``, ``timeout``) and listed.
* "Not docked within 280 s" (the paper's ∞*, :data:`avrd_common.constants.TIME_LIMIT`) = completed runs with
  ``outcome != "docked"`` or ``sim_time_s > 280``; its share is over completed runs.
* Ours: median and IQR (25th/75th percentiles, numpy's linear interpolation) of time and fuel over the
  *docked* runs, as the brief asks. The paper's median was evidently taken over all runs with a non-docking
  run counting as ∞ (otherwise "∞" could not be a median), so we also give that **paper-style median**:
  the median over completed runs where a run not docked within 280 s counts as +∞ (for time *and* fuel).
* ``wilson_interval(k, 0)`` returns the uninformative ``(0.0, 1.0)``; the summary then gives no rate.

The counts, success rate, outcomes and time/fuel quartiles of a cell are the campaign's own per-cell
summariser (:func:`avrd_bringup.campaign.summary.summarise_runs`); the Wilson interval and quartiles are
:mod:`avrd_common.stats`.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from avrd_common.constants import TIME_LIMIT
from avrd_common.outcomes import Outcome
from avrd_common.stats import quartiles, wilson_interval

from ..campaign.summary import summarise_runs

STATUSES = ("ok", "failed", "timeout")
PROFILE_ORDER = ("phase2", "phase3", "modern")
POOLED = "all"
"""The ``axis`` value of a summary pooled over tumble axes."""

INF = math.inf


def _num(value: Any) -> float | None:
    """A finite float or None (null, strings, bools, NaN and ±inf are "no value")."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    v = float(value)
    return v if math.isfinite(v) else None


def clean_row(row: Any) -> tuple[dict[str, Any] | None, str]:
    """Normalise one results.jsonl object; ``(None, reason)`` when it cannot be placed in a cell.

    A row needs a ``profile`` (str) and a finite ``rate_deg_h``; ``axis`` defaults to "unknown"; an unknown
    ``status`` is treated as "failed" (a run we cannot trust); numeric fields become float or None.
    """
    if not isinstance(row, Mapping):
        return None, f"not a JSON object ({type(row).__name__})"
    profile = row.get("profile")
    if not isinstance(profile, str) or not profile:
        return None, f"run {row.get('run_id', '?')}: no profile"
    rate = _num(row.get("rate_deg_h"))
    if rate is None:
        return None, f"run {row.get('run_id', '?')}: no valid rate_deg_h ({row.get('rate_deg_h')!r})"
    axis = row.get("axis")
    status = row.get("status")
    outcome = row.get("outcome")
    out = {
        "run_id": str(row.get("run_id", "")),
        "profile": profile,
        "axis": axis if isinstance(axis, str) and axis else "unknown",
        "rate_deg_h": rate,
        "index": row.get("index"),
        "seed": row.get("seed"),
        "status": status if status in STATUSES else "failed",
        "error": str(row.get("error") or ("" if status in STATUSES else f"unknown status {status!r}")),
        "outcome": outcome if isinstance(outcome, str) else None,
        "trajectory": row.get("trajectory") if isinstance(row.get("trajectory"), str) else None,
        "replay": str(row.get("replay") or ""),
    }
    for key in ("sim_time_s", "fuel_used_kg", "misalignment_deg", "closing_speed_mps", "lateral_miss_m",
                "wall_time_s", "worker_rss_mb", "fuel_translation_kg", "fuel_attitude_kg", "time_hidden_s",
                "time_hidden_max_s", "phase_deg"):
        out[key] = _num(row.get(key))
    return out, ""


def _profile_key(profile: str) -> tuple[int, str]:
    return (PROFILE_ORDER.index(profile) if profile in PROFILE_ORDER else len(PROFILE_ORDER), profile)


def _summarise_cell(profile: str, axis: str, rate: float, cell: list[dict[str, Any]]) -> dict[str, Any]:
    base = summarise_runs(cell)
    ok = [r for r in cell if r["status"] == "ok"]
    docked = [r for r in ok if r["outcome"] == Outcome.DOCKED]

    def docked_in_time(r: dict[str, Any]) -> bool:
        return r["outcome"] == Outcome.DOCKED and not (r["sim_time_s"] is not None and r["sim_time_s"] > TIME_LIMIT)

    n, k = base["completed"], base["docked"]
    lo, hi = wilson_interval(k, n)
    mis, _, _ = quartiles([r["misalignment_deg"] for r in docked if r["misalignment_deg"] is not None])
    late = sum(1 for r in ok if not docked_in_time(r))
    # paper-style medians: a run not docked within 280 s counts as +inf (time and fuel)
    ps_time = [r["sim_time_s"] if docked_in_time(r) else INF for r in ok]
    ps_fuel = [r["fuel_used_kg"] if docked_in_time(r) else INF for r in ok]
    ps_ok = n > 0 and all(v is not None for v in ps_time + ps_fuel)
    failed = sum(1 for r in cell if r["status"] == "failed")
    timeout = sum(1 for r in cell if r["status"] == "timeout")
    # counted as the report counted: runs stopped at 280 s, so "docked" means docked within 280 s
    in_time = [r for r in ok if docked_in_time(r)]
    k280 = len(in_time)
    lo280, hi280 = wilson_interval(k280, n)
    t280 = quartiles([r["sim_time_s"] for r in in_time if r["sim_time_s"] is not None])
    f280 = quartiles([r["fuel_used_kg"] for r in in_time if r["fuel_used_kg"] is not None])
    ftr = quartiles([r.get("fuel_translation_kg") for r in in_time if r.get("fuel_translation_kg") is not None])
    fat = quartiles([r.get("fuel_attitude_kg") for r in in_time if r.get("fuel_attitude_kg") is not None])
    hid = quartiles([r.get("time_hidden_s") for r in ok if r.get("time_hidden_s") is not None])
    mis_q = quartiles([r["misalignment_deg"] for r in in_time if r["misalignment_deg"] is not None])
    return {
        "docked_280": k280,
        "success_280": k280 / n if n else None,
        "success_280_lo": lo280 if n else None,
        "success_280_hi": hi280 if n else None,
        "time_280_median_s": t280[0], "time_280_p25_s": t280[1], "time_280_p75_s": t280[2],
        "fuel_280_median_kg": f280[0], "fuel_280_p25_kg": f280[1], "fuel_280_p75_kg": f280[2],
        "fuel_translation_median_kg": ftr[0], "fuel_attitude_median_kg": fat[0],
        "time_hidden_median_s": hid[0], "time_hidden_p25_s": hid[1], "time_hidden_p75_s": hid[2],
        "misalignment_280_median_deg": mis_q[0], "misalignment_280_p25_deg": mis_q[1],
        "misalignment_280_p75_deg": mis_q[2],
        "profile": profile,
        "axis": axis,
        "rate_deg_h": rate,
        "runs": base["runs"],
        "completed": n,
        "docked": k,
        "success_rate": base["success_rate"],
        "success_lo": lo if n else None,
        "success_hi": hi if n else None,
        "crashed": base["crashed"],
        "outcomes": base["outcomes"],
        "time_median_s": base["time_median_s"],
        "time_p25_s": base["time_p25_s"],
        "time_p75_s": base["time_p75_s"],
        "fuel_median_kg": base["fuel_median_kg"],
        "fuel_p25_kg": base["fuel_p25_kg"],
        "fuel_p75_kg": base["fuel_p75_kg"],
        "misalignment_median_deg": mis,
        "not_docked_280": late,
        "not_docked_280_share": late / n if n else None,
        "paper_style_time_s": float(np.median(ps_time)) if ps_ok else None,
        "paper_style_fuel_kg": float(np.median(ps_fuel)) if ps_ok else None,
        "failed": failed,
        "timeout": timeout,
        "failed_or_timeout": failed + timeout,
    }


def summarise(rows: list[dict]) -> list[dict]:
    """Per-cell statistics of a campaign (Table IV-2's quantities and more).

    One dict per profile × rate pooled over tumble axes (``axis == "all"``), followed by one per
    profile × axis × rate, ordered by profile (phase2, phase3, others), rate, then axis. Rows that cannot be
    placed in a cell (see :func:`clean_row`) are ignored. Keys: profile, axis, rate_deg_h, runs, completed,
    docked, success_rate, success_lo, success_hi (95 % Wilson), crashed, outcomes, time_median_s,
    time_p25_s, time_p75_s, fuel_median_kg, fuel_p25_kg, fuel_p75_kg, misalignment_median_deg,
    not_docked_280, not_docked_280_share, paper_style_time_s, paper_style_fuel_kg, failed, timeout,
    failed_or_timeout. Statistics with no data are None.
    """
    clean = [c for c in (clean_row(r)[0] for r in rows) if c is not None]
    pooled: dict[tuple[str, float], list[dict[str, Any]]] = {}
    per_axis: dict[tuple[str, float, str], list[dict[str, Any]]] = {}
    for r in clean:
        pooled.setdefault((r["profile"], r["rate_deg_h"]), []).append(r)
        per_axis.setdefault((r["profile"], r["rate_deg_h"], r["axis"]), []).append(r)
    out = [_summarise_cell(p, POOLED, rate, cell) for (p, rate), cell in pooled.items()]
    out += [_summarise_cell(p, axis, rate, cell) for (p, rate, axis), cell in per_axis.items()]
    out.sort(key=lambda s: (_profile_key(s["profile"]), s["rate_deg_h"], s["axis"] != POOLED, s["axis"]))
    return out

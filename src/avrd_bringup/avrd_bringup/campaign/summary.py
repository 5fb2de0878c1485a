"""Summaries of a campaign's rows: per-cell statistics, the docked/total table, worker memory over the runs.

:func:`summarise_runs` is the one per-cell summariser: the report (:mod:`avrd_bringup.report.stats`) builds its
Table IV-2 cells on it, and :func:`cell_statistics` applies it per (profile, axis, rate) cell, which is what
``./avrd batch`` tabulates. A row without ``status`` counts as completed (``./avrd batch`` rows have none).
Medians and quartiles are :func:`avrd_common.stats.quartiles` (numpy's linear interpolation) over the docked
runs.
"""
from __future__ import annotations

import sys
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from avrd_common.outcomes import Outcome
from avrd_common.stats import quartiles

from .plan import num_text
from .store import _clean

CellKey = tuple[str, str, float]
"""(profile, axis, rate_deg_h)."""


# --- per cell ----------------------------------------------------------------------------------------------
def group_cells(rows: Iterable[Mapping[str, Any]]) -> dict[CellKey, list[Mapping[str, Any]]]:
    """The rows of each (profile, axis, float rate) cell, cells in first-seen order."""
    cells: dict[CellKey, list[Mapping[str, Any]]] = {}
    for r in rows:
        cells.setdefault((r["profile"], r["axis"], float(r["rate_deg_h"])), []).append(r)
    return cells


def _count(items: Iterable[str]) -> dict[str, int]:
    out: dict[str, int] = {}
    for it in items:
        out[it] = out.get(it, 0) + 1
    return dict(sorted(out.items()))


def summarise_runs(rows: Iterable[Mapping[str, Any]]) -> dict[str, Any]:
    """What one cell's runs say: counts, success rate, outcomes, time and fuel of the docked runs.

    Keys: runs (all rows), completed (``status == "ok"``, or no status), docked, success_rate (docked /
    completed, None when nothing completed), crashed, outcomes (count per outcome string of the completed
    runs, ``"none"`` for no outcome, sorted), time_median_s, time_p25_s, time_p75_s, fuel_median_kg,
    fuel_p25_kg, fuel_p75_kg (over the docked runs that have the value; None when there is none).
    """
    rows = list(rows)
    ok = [r for r in rows if r.get("status", "ok") == "ok"]
    docked = [r for r in ok if r.get("outcome") == Outcome.DOCKED]
    n, k = len(ok), len(docked)
    t_med, t25, t75 = quartiles(r["sim_time_s"] for r in docked if r.get("sim_time_s") is not None)
    f_med, f25, f75 = quartiles(r["fuel_used_kg"] for r in docked if r.get("fuel_used_kg") is not None)
    return {
        "runs": len(rows),
        "completed": n,
        "docked": k,
        "success_rate": k / n if n else None,
        "crashed": sum(1 for r in ok if r.get("outcome") == Outcome.CRASHED),
        "outcomes": _count(str(r.get("outcome") or "none") for r in ok),
        "time_median_s": t_med,
        "time_p25_s": t25,
        "time_p75_s": t75,
        "fuel_median_kg": f_med,
        "fuel_p25_kg": f25,
        "fuel_p75_kg": f75,
    }


def cell_statistics(rows: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """:func:`summarise_runs` per (profile, axis, rate) cell, first-seen order, with profile, axis, rate_deg_h."""
    return [{"profile": p, "axis": axis, "rate_deg_h": rate, **summarise_runs(cell)}
            for (p, axis, rate), cell in group_cells(rows).items()]


def cell_summary(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """Docked / total (and failures) per (profile, axis, rate) cell, in first-seen order."""
    return [{"profile": p, "axis": axis, "rate_deg_h": rate, "total": len(cell),
             "docked": sum(r.get("outcome") == Outcome.DOCKED for r in cell),
             "failed": sum(r.get("status") == "failed" for r in cell),
             "timeout": sum(r.get("status") == "timeout" for r in cell)}
            for (p, axis, rate), cell in group_cells(rows).items()]


# --- memory --------------------------------------------------------------------------------------------
def memory_profile(rows: Iterable[dict[str, Any]], flat_mb_per_run: float = 1.0) -> dict[str, Any]:
    """Worker RSS over the runs each worker did (file order = its run order: one thread per worker).

    Per worker: runs, first/last/max RSS (MB), growth (last − first) and the least-squares slope in MB per
    run. The first run of a worker carries the imports and caches of the stages (tens of MB), so with 3 or
    more runs the slope leaves it out (``slope_mb_per_run`` measures a leak, not the warm-up). ``flat`` is
    True when no worker with 3 or more runs has a slope above ``flat_mb_per_run`` (None: too few runs).
    """
    series: dict[int, list[float]] = {}
    for r in rows:
        pid, rss = r.get("worker_pid"), _clean(r.get("worker_rss_mb"))
        if pid is not None and rss is not None:
            series.setdefault(int(pid), []).append(rss)
    workers = {}
    for pid, rss in series.items():
        y = np.asarray(rss)
        steady = y[1:] if len(y) >= 3 else y
        slope = float(np.polyfit(np.arange(len(steady)), steady, 1)[0]) if len(steady) >= 2 else 0.0
        workers[str(pid)] = {"runs": len(y), "first_mb": float(y[0]), "last_mb": float(y[-1]),
                             "max_mb": float(y.max()), "growth_mb": float(y[-1] - y[0]), "slope_mb_per_run": slope}
    judged = [w for w in workers.values() if w["runs"] >= 3]
    return {
        "workers": workers,
        "max_growth_mb": max((w["growth_mb"] for w in workers.values()), default=0.0),
        "max_slope_mb_per_run": max((w["slope_mb_per_run"] for w in workers.values()), default=0.0),
        "flat": all(w["slope_mb_per_run"] <= flat_mb_per_run for w in judged) if judged else None,
        "flat_threshold_mb_per_run": flat_mb_per_run,
    }


# --- printed -------------------------------------------------------------------------------------------
def print_summary(result: dict[str, Any], file=None) -> None:
    """The human summary of :func:`avrd_bringup.campaign.driver.run_campaign`'s result."""
    file = file or sys.stdout
    print(f"campaign {result['out_dir']}: {result['total']} runs ({result['ran']} run now, {result['skipped']} "
          f"already done), {result['docked']} docked, wall {result['wall_time_s']:.1f} s", file=file)
    print(f"{'profile':8s} {'axis':6s} {'rate deg/h':>10s} {'docked/total':>13s} {'failed':>7s} {'timeout':>8s}",
          file=file)
    for c in result["cells"]:
        print(f"{c['profile']:8s} {c['axis']:6s} {num_text(c['rate_deg_h']):>10s} "
              f"{c['docked']:>6d}/{c['total']:<6d} {c['failed']:>7d} {c['timeout']:>8d}", file=file)
    mem = result.get("memory", {})
    if mem.get("workers"):
        print(f"worker RSS: max growth {mem['max_growth_mb']:.1f} MB, max slope {mem['max_slope_mb_per_run']:.2f} "
              f"MB/run (flat: {mem['flat']})", file=file)

"""Campaign report builder (issue 6): our Monte-Carlo campaign next to MCR-84-502 §IV.

Reads a campaign directory written by the campaign runner (``campaign.json``, ``results.jsonl``, ``traj/*.npz``,
optional ``table_iv1.json``; formats in the project's "Shared formats") and writes ``report.md`` plus PNG figures
(:mod:`avrd_bringup.figures`). Pure Python (numpy, matplotlib); no ROS.

What is compared (seed §IV):

* **Table IV-2** "Comparison of Fuel Use and Time of Flight for Old and New Systems": median time and median fuel
  per pitch/yaw tumble rate. The project reads the OCR's column groups as swapped (digest §5, "Project reading"):
  new (Phase 3) 1000: 192 s / 28.4 kg, 2000: 279 s / 54.7 kg, 3000: 201 s / 27.2 kg, 4000: 201 s / 31.2 kg;
  old (Phase 2) 1000: 227 s / 53.9 kg and "∞*" (no chance of docking within 280 s, simulation terminated)
  at 2000-4000 deg/h.
* **Table IV-1** "Measurement Errors" (from ``table_iv1.json``, the output of ``./avrd measure-errors --json``).

Choices where the seed or the brief is unclear (all documented in the report too):

* Success rate = docked / *completed* runs (``status == "ok"``). Failed or timed-out runs are software
  failures, not docking outcomes; they are counted separately (``failed``, ``timeout``) and listed.
* "Not docked within 280 s" (the paper's ∞*, :data:`avrd_common.constants.TIME_LIMIT`) = completed runs with
  ``outcome != "docked"`` or ``sim_time_s > 280``; its share is over completed runs.
* Ours: median and IQR (25th/75th percentiles, numpy's linear interpolation) of time and fuel over the
  *docked* runs, as the brief asks. The paper's median was evidently taken over all runs with a non-docking
  run counting as ∞ (otherwise "∞" could not be a median), so we also give that **paper-style median**:
  the median over completed runs where a run not docked within 280 s counts as +∞ (for time *and* fuel).
* Rows whose ``run_id`` repeats (a resumed campaign) keep the last line; unreadable lines (e.g. a line
  being appended while we read) are skipped and reported.
* ``wilson_interval(k, 0)`` returns the uninformative ``(0.0, 1.0)``; the summary then gives no rate.
"""
from __future__ import annotations

import datetime as dt
import json
import math
import os
import pathlib
import platform
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from avrd_common.constants import TIME_LIMIT

Z95 = 1.959964
"""Two-sided 95 % standard-normal quantile."""

STATUSES = ("ok", "failed", "timeout")
PROFILE_ORDER = ("phase2", "phase3")
PROFILE_LABEL = {"phase2": "old (Phase 2)", "phase3": "new (Phase 3)"}
POOLED = "all"
"""The ``axis`` value of a summary pooled over tumble axes."""

INF = math.inf
PAPER_TABLE_IV2: dict[tuple[str, float], tuple[float, float]] = {
    ("phase3", 1000.0): (192.0, 28.4),
    ("phase3", 2000.0): (279.0, 54.7),
    ("phase3", 3000.0): (201.0, 27.2),
    ("phase3", 4000.0): (201.0, 31.2),
    ("phase2", 1000.0): (227.0, 53.9),
    ("phase2", 2000.0): (INF, INF),
    ("phase2", 3000.0): (INF, INF),
    ("phase2", 4000.0): (INF, INF),
}
"""Table IV-2, project reading (groups swapped): (median time s, median fuel kg); ∞ = no chance within 280 s."""

MAX_FAILED_LISTED = 20


# --------------------------------------------------------------------------------------------- statistics
def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion k/n (95 % by default).

    Why Wilson: with tens of runs per cell and rates near 0 or 1 the normal (Wald) interval collapses to zero
    width or leaves [0, 1]; Wilson's does not. ``p̂ = k/n``,
    ``centre = (p̂ + z²/2n) / (1 + z²/n)``, ``half = z / (1 + z²/n) · sqrt(p̂(1 − p̂)/n + z²/4n²)``.
    Raises ValueError for k < 0, k > n or a non-positive z; n = 0 gives (0.0, 1.0).
    """
    try:
        integral = not isinstance(k, bool) and not isinstance(n, bool) and int(k) == k and int(n) == n
    except (TypeError, ValueError, OverflowError):
        integral = False
    if not integral:
        raise ValueError(f"wilson_interval needs integer counts, got k={k!r}, n={n!r}")
    k, n = int(k), int(n)
    if n < 0 or k < 0 or k > n:
        raise ValueError(f"wilson_interval needs 0 <= k <= n, got k={k}, n={n}")
    if not (math.isfinite(z) and z > 0.0):
        raise ValueError(f"wilson_interval needs a positive finite z, got {z!r}")
    if n == 0:
        return 0.0, 1.0
    p = k / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2.0 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n))
    lo, hi = max(0.0, centre - half), min(1.0, centre + half)
    # exact at the ends (rounding can leave 1e-17 instead of 0)
    return (0.0 if k == 0 else lo), (1.0 if k == n else hi)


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
                "wall_time_s", "worker_rss_mb"):
        out[key] = _num(row.get(key))
    return out, ""


def _profile_key(profile: str) -> tuple[int, str]:
    return (PROFILE_ORDER.index(profile) if profile in PROFILE_ORDER else len(PROFILE_ORDER), profile)


def _quartiles(values: list[float]) -> tuple[float | None, float | None, float | None]:
    if not values:
        return None, None, None
    p25, p50, p75 = np.percentile(np.asarray(values, dtype=float), [25.0, 50.0, 75.0])
    return float(p50), float(p25), float(p75)


def _summarise_cell(profile: str, axis: str, rate: float, cell: list[dict[str, Any]]) -> dict[str, Any]:
    ok = [r for r in cell if r["status"] == "ok"]
    docked = [r for r in ok if r["outcome"] == "docked"]

    def docked_in_time(r: dict[str, Any]) -> bool:
        return r["outcome"] == "docked" and not (r["sim_time_s"] is not None and r["sim_time_s"] > TIME_LIMIT)

    n, k = len(ok), len(docked)
    lo, hi = wilson_interval(k, n)
    t_med, t25, t75 = _quartiles([r["sim_time_s"] for r in docked if r["sim_time_s"] is not None])
    f_med, f25, f75 = _quartiles([r["fuel_used_kg"] for r in docked if r["fuel_used_kg"] is not None])
    mis, _, _ = _quartiles([r["misalignment_deg"] for r in docked if r["misalignment_deg"] is not None])
    late = sum(1 for r in ok if not docked_in_time(r))
    # paper-style medians: a run not docked within 280 s counts as +inf (time and fuel)
    ps_time = [r["sim_time_s"] if docked_in_time(r) else INF for r in ok]
    ps_fuel = [r["fuel_used_kg"] if docked_in_time(r) else INF for r in ok]
    ps_ok = n > 0 and all(v is not None for v in ps_time + ps_fuel)
    failed = sum(1 for r in cell if r["status"] == "failed")
    timeout = sum(1 for r in cell if r["status"] == "timeout")
    return {
        "profile": profile,
        "axis": axis,
        "rate_deg_h": rate,
        "runs": len(cell),
        "completed": n,
        "docked": k,
        "success_rate": k / n if n else None,
        "success_lo": lo if n else None,
        "success_hi": hi if n else None,
        "crashed": sum(1 for r in ok if r["outcome"] == "crashed"),
        "outcomes": _count(r["outcome"] or "none" for r in ok),
        "time_median_s": t_med,
        "time_p25_s": t25,
        "time_p75_s": t75,
        "fuel_median_kg": f_med,
        "fuel_p25_kg": f25,
        "fuel_p75_kg": f75,
        "misalignment_median_deg": mis,
        "not_docked_280": late,
        "not_docked_280_share": late / n if n else None,
        "paper_style_time_s": float(np.median(ps_time)) if ps_ok else None,
        "paper_style_fuel_kg": float(np.median(ps_fuel)) if ps_ok else None,
        "failed": failed,
        "timeout": timeout,
        "failed_or_timeout": failed + timeout,
    }


def _count(items: Iterable[str]) -> dict[str, int]:
    out: dict[str, int] = {}
    for it in items:
        out[it] = out.get(it, 0) + 1
    return dict(sorted(out.items()))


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


# --------------------------------------------------------------------------------------------- loading
def load_results(path: pathlib.Path) -> tuple[list[dict[str, Any]], list[str]]:
    """Rows of ``results.jsonl`` (raw dicts, last line per run_id wins) and the problems met reading it."""
    problems: list[str] = []
    by_id: dict[str, dict[str, Any]] = {}
    anonymous: list[dict[str, Any]] = []
    duplicates = 0
    with open(path, encoding="utf-8", errors="replace") as fh:
        for lineno, line in enumerate(fh, 1):
            if not line.strip():
                continue
            try:
                obj = json.loads(line)
            except json.JSONDecodeError as exc:
                problems.append(f"results.jsonl line {lineno}: unreadable JSON ({exc.msg}), skipped")
                continue
            if not isinstance(obj, dict):
                problems.append(f"results.jsonl line {lineno}: not a JSON object, skipped")
                continue
            rid = obj.get("run_id")
            if isinstance(rid, str) and rid:
                duplicates += rid in by_id
                by_id[rid] = obj
            else:
                anonymous.append(obj)
    if duplicates:
        problems.append(f"results.jsonl: {duplicates} repeated run_id line(s); the last line of each run was kept")
    return list(by_id.values()) + anonymous, problems


def _load_json(path: pathlib.Path, problems: list[str]) -> dict[str, Any] | None:
    if not path.exists():
        return None
    try:
        obj = json.loads(path.read_text(encoding="utf-8", errors="replace"))
    except (OSError, json.JSONDecodeError) as exc:
        problems.append(f"{path.name}: unreadable ({exc})")
        return None
    if not isinstance(obj, dict):
        problems.append(f"{path.name}: not a JSON object")
        return None
    return obj


def _load_table_iv1(path: pathlib.Path, problems: list[str]) -> dict[str, Any] | None:
    """table_iv1.json, or its last JSON line when the file holds a whole ``measure-errors`` log."""
    if not path.exists():
        return None
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        problems.append(f"table_iv1.json: unreadable ({exc})")
        return None
    for candidate in (text, *reversed([ln for ln in text.splitlines() if ln.strip()])):
        try:
            obj = json.loads(candidate)
        except json.JSONDecodeError:
            continue
        if isinstance(obj, dict) and isinstance(obj.get("rows"), list):
            return obj
    problems.append("table_iv1.json: no JSON object with a 'rows' list")
    return None


# --------------------------------------------------------------------------------------------- formatting
def _f(x: float | None, nd: int = 1) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    if math.isinf(x):
        return "∞"
    return f"{x:.{nd}f}"


def _pct(x: float | None) -> str:
    return "—" if x is None else f"{100.0 * x:.1f} %"


def _med_iqr(med: float | None, p25: float | None, p75: float | None, nd: int) -> str:
    if med is None:
        return "— (none docked)"
    return f"{_f(med, nd)} [{_f(p25, nd)}, {_f(p75, nd)}]"


def _paper_cell(value: float | None, nd: int) -> str:
    if value is None:
        return "— (not in paper)"
    return "∞ (no chance in 280 s)" if math.isinf(value) else _f(value, nd)


def _success(s: dict[str, Any]) -> str:
    if s["success_rate"] is None:
        return "— (no completed run)"
    return f"{_pct(s['success_rate'])} [{_pct(s['success_lo'])}, {_pct(s['success_hi'])}]"


def _rate(rate: float) -> str:
    return f"{rate:g}"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return lines


def _stats_row(s: dict[str, Any]) -> list[str]:
    return [
        f"{s['docked']}/{s['completed']}",
        _success(s),
        str(s["crashed"]),
        _f(s["misalignment_median_deg"], 1),
        f"{s['not_docked_280']}/{s['completed']} ({_pct(s['not_docked_280_share'])})",
        f"{s['failed']}/{s['timeout']}",
    ]


def _section_header(campaign: dict[str, Any] | None, rows: list[dict[str, Any]], out_dir: pathlib.Path,
                    results_path: pathlib.Path) -> list[str]:
    lines = ["# AVRD campaign report", "",
             f"Campaign directory: `{out_dir}`. Built {dt.datetime.now().isoformat(timespec='seconds')} "
             f"on {platform.node() or 'unknown host'}. Compared with MCR-84-502 (Tietz, 1984) §IV.", ""]
    if campaign is None:
        lines += ["**campaign.json is missing or unreadable**: campaign parameters, machine and wall time unknown; "
                  "completeness against the planned grid not checked.", ""]
    else:
        m = campaign.get("machine") if isinstance(campaign.get("machine"), dict) else {}
        wall = _num(campaign.get("wall_time_s"))
        note = ""
        if wall is None:
            # unfinished campaign: estimate from the start time to the last append to results.jsonl
            try:
                start = dt.datetime.fromisoformat(str(campaign.get("started")))
                end = dt.datetime.fromtimestamp(os.path.getmtime(results_path), tz=start.tzinfo)
                wall = max((end - start).total_seconds(), 0.0) or None
                note = " (campaign unfinished: estimated from 'started' to the last results.jsonl write)"
            except (TypeError, ValueError, OSError):
                wall = None
        rpm = f"{len(rows) / (wall / 60.0):.2f}" if wall else "—"
        params = [
            ["profiles", ", ".join(map(str, campaign.get("profiles") or [])) or "—"],
            ["tumble rates (deg/h)", ", ".join(map(str, campaign.get("rates") or [])) or "—"],
            ["tumble axes", ", ".join(map(str, campaign.get("axes") or [])) or "—"],
            ["runs per cell", str(campaign.get("runs", "—"))],
            ["campaign seed", str(campaign.get("campaign_seed", "—"))],
            ["workers", str(campaign.get("workers", "—"))],
            ["scheduler", str(campaign.get("scheduler") or "local")],
            ["time limit (s)", str(campaign.get("time_limit_s", "—"))],
            ["started / finished", f"{campaign.get('started', '—')} / {campaign.get('finished') or 'not finished'}"],
            ["wall time (s)", f"{_f(wall, 1)}{note}"],
            ["runs recorded / runs per minute", f"{len(rows)} / {rpm}"],
            ["machine", f"{m.get('cores', '?')} cores, {m.get('memory_gb', '?')} GB, Python {m.get('python', '?')}, "
                        f"{m.get('platform', '?')}"],
            ["command", f"`{campaign.get('command', '—')}`"],
        ]
        lines += _table(["parameter", "value"], params) + [""]
    walls = [w for w in (_num(r.get("wall_time_s")) for r in rows) if w is not None]
    rss = [w for w in (_num(r.get("worker_rss_mb")) for r in rows) if w is not None]
    if walls:
        lines += [f"Per-run wall time: median {np.median(walls):.1f} s, max {max(walls):.1f} s, total "
                  f"{sum(walls):.0f} s; peak worker RSS {_f(max(rss) if rss else None, 0)} MB.", ""]
    return lines


def _section_completeness(campaign: dict[str, Any] | None, clean: list[dict[str, Any]],
                          problems: list[str]) -> list[str]:
    lines = ["## Completeness", ""]
    missing: list[str] = []
    if campaign is not None:
        expected = _num(campaign.get("runs"))
        have: dict[tuple[str, str, float], int] = {}
        for r in clean:
            key = (r["profile"], r["axis"], r["rate_deg_h"])
            have[key] = have.get(key, 0) + 1
        for p in campaign.get("profiles") or []:
            for axis in campaign.get("axes") or []:
                for rate in campaign.get("rates") or []:
                    rate_f = _num(rate)
                    if rate_f is None:
                        continue
                    got = have.get((str(p), str(axis), rate_f), 0)
                    if got == 0:
                        missing.append(f"{p} / {axis} / {_rate(rate_f)} deg/h: no runs")
                    elif expected is not None and got < expected:
                        missing.append(f"{p} / {axis} / {_rate(rate_f)} deg/h: {got} of {int(expected)} runs")
    if missing:
        lines += ["Cells missing or incomplete against campaign.json:", ""] + [f"- {m}" for m in missing] + [""]
    elif campaign is not None:
        lines += ["Every planned cell (profile × axis × rate) has its runs.", ""]
    if problems:
        lines += ["Problems met while reading:", ""] + [f"- {p}" for p in problems] + [""]
    return lines


def _section_table_iv2(summary: list[dict[str, Any]]) -> list[str]:
    lines = ["## Table IV-2: fuel use and time of flight, old (Phase 2) and new (Phase 3) systems", "",
             "Paper values: project reading of Table IV-2 (OCR column groups swapped, digest §5). Ours: median "
             "[25th, 75th percentile] over the docked runs; *paper-style* median: over all completed runs with a "
             "run not docked within 280 s counted as ∞ (how the paper's ∞ entries arise). Success: docked / "
             "completed runs, 95 % Wilson interval. Misalignment: median over docked runs. Failed/timeout: software "
             "failures, not in the rates.", ""]
    others = sorted({s["axis"] for s in summary if s["axis"] not in (POOLED, "pitch", "yaw")})
    if others:
        lines += [f"Note: Table IV-2 is for pitch or yaw tumble; the pooled rows below also hold runs about "
                  f"{', '.join(others)} (see the per-axis table).", ""]
    pooled = {(s["profile"], s["rate_deg_h"]): s for s in summary if s["axis"] == POOLED}
    keys = sorted(set(pooled) | set(PAPER_TABLE_IV2), key=lambda k: (_profile_key(k[0]), k[1]))
    header = ["system", "rate (deg/h)", "paper time (s)", "ours time (s)", "paper fuel (kg)", "ours fuel (kg)",
              "ours paper-style time / fuel", "docked", "success [95 % CI]", "crashed", "misalign. (deg)",
              "not docked in 280 s", "failed/timeout"]
    rows = []
    for key in keys:
        paper = PAPER_TABLE_IV2.get(key)
        label = PROFILE_LABEL.get(key[0], key[0])
        base = [label, _rate(key[1]), _paper_cell(paper[0] if paper else None, 0)]
        s = pooled.get(key)
        if s is None:
            rows.append(base[:3] + ["no runs", _paper_cell(paper[1] if paper else None, 1)] + ["no runs"] * 8)
            continue
        rows.append(base + [
            _med_iqr(s["time_median_s"], s["time_p25_s"], s["time_p75_s"], 1),
            _paper_cell(paper[1] if paper else None, 1),
            _med_iqr(s["fuel_median_kg"], s["fuel_p25_kg"], s["fuel_p75_kg"], 2),
            f"{_f(s['paper_style_time_s'], 1)} / {_f(s['paper_style_fuel_kg'], 2)}",
            *_stats_row(s),
        ])
    lines += _table(header, rows) + [""]
    axis_rows = [s for s in summary if s["axis"] != POOLED]
    if axis_rows:
        lines += ["### Per tumble axis", ""]
        header = ["system", "axis", "rate (deg/h)", "ours time (s)", "ours fuel (kg)", "docked", "success [95 % CI]",
                  "crashed", "misalign. (deg)", "not docked in 280 s", "failed/timeout", "outcomes"]
        rows = [[PROFILE_LABEL.get(s["profile"], s["profile"]), s["axis"], _rate(s["rate_deg_h"]),
                 _med_iqr(s["time_median_s"], s["time_p25_s"], s["time_p75_s"], 1),
                 _med_iqr(s["fuel_median_kg"], s["fuel_p25_kg"], s["fuel_p75_kg"], 2), *_stats_row(s),
                 ", ".join(f"{k}: {v}" for k, v in s["outcomes"].items()) or "—"] for s in axis_rows]
        lines += _table(header, rows) + [""]
    return lines


PAPER_TABLE_IV1 = {10.0: (0.141, 0.100, 0.362), 25.0: (0.318, 0.0964, 0.628), 50.0: (1.76, 0.303, 0.941),
                   100.0: (9.80, 0.970, 1.85), 286.0: (117.0, 6.32, 9.33)}
"""Table IV-1 verbatim: range m → (x 1σ m, y/z 1σ m, attitude 1σ deg), broadcast camera."""


def _ratio(ours: float | None, paper: float | None) -> float | None:
    if ours is None or paper is None or paper == 0.0 or math.isinf(paper):
        return None
    return ours / paper


def table_iv1_rows(table: dict[str, Any]) -> list[dict[str, Any]]:
    """Rows of table_iv1.json with the paper's values filled in (from the file, else Table IV-1) and ratios."""
    out = []
    for raw in table.get("rows") or []:
        if not isinstance(raw, dict) or _num(raw.get("range_m")) is None:
            continue
        rng = _num(raw.get("range_m"))
        fallback = PAPER_TABLE_IV1.get(rng, (None, None, None))
        row: dict[str, Any] = {"range_m": rng, "valid_fraction": _num(raw.get("valid_fraction"))}
        for i, name in enumerate(("x_sigma_m", "yz_sigma_m", "attitude_sigma_deg")):
            ours = _num(raw.get(name))
            paper = _num(raw.get("paper_" + name))
            paper = paper if paper is not None else fallback[i]
            row[name], row["paper_" + name], row["ratio_" + name] = ours, paper, _ratio(ours, paper)
        out.append(row)
    return sorted(out, key=lambda r: r["range_m"])


def _section_table_iv1(table: dict[str, Any] | None) -> tuple[list[str], list[dict[str, Any]]]:
    lines = ["## Table IV-1: measurement errors (1σ)", ""]
    if table is None:
        return lines + ["table_iv1.json not present: run `./avrd measure-errors --json` and save its last line as "
                        "table_iv1.json in the campaign directory.", ""], []
    rows = table_iv1_rows(table)
    if not rows:
        return lines + ["table_iv1.json has no usable rows.", ""], []
    lines += [f"Camera: {table.get('camera', '?')}. Ratio = ours / paper.", ""]
    header = ["range (m)", "x ours", "x paper", "x ratio", "y/z ours", "y/z paper", "y/z ratio", "att. ours (deg)",
              "att. paper (deg)", "att. ratio", "valid fraction"]
    body = []
    for r in rows:
        cells = [_f(r["range_m"], 0)]
        for name in ("x_sigma_m", "yz_sigma_m", "attitude_sigma_deg"):
            cells += [_f(r[name], 3), _f(r["paper_" + name], 3), _f(r["ratio_" + name], 2)]
        cells.append(_f(r["valid_fraction"], 3))
        body.append(cells)
    return lines + _table(header, body) + [""], rows


def differences(summary: list[dict[str, Any]], iv1_rows: list[dict[str, Any]]) -> list[str]:
    """Factual statements where ours differ from the paper (computed; interpretation is left to the reader)."""
    out: list[str] = []
    pooled = {(s["profile"], s["rate_deg_h"]): s for s in summary if s["axis"] == POOLED}
    for key in sorted(PAPER_TABLE_IV2, key=lambda k: (_profile_key(k[0]), k[1])):
        p_time, p_fuel = PAPER_TABLE_IV2[key]
        cell = f"{PROFILE_LABEL.get(key[0], key[0])} at {_rate(key[1])} deg/h"
        s = pooled.get(key)
        if s is None or s["completed"] == 0:
            out.append(f"{cell}: no completed runs of ours to compare.")
            continue
        within = s["completed"] - s["not_docked_280"]
        share = f"{within}/{s['completed']} ({_pct(within / s['completed'])}) docked within 280 s"
        if math.isinf(p_time):
            if s["paper_style_time_s"] is not None and math.isinf(s["paper_style_time_s"]):
                out.append(f"{cell}: paper ∞ (no chance in 280 s); ours also ∞ paper-style ({share}).")
            else:
                out.append(f"{cell}: paper ∞ (no chance in 280 s); ours {share}, paper-style median time "
                           f"{_f(s['paper_style_time_s'], 1)} s, fuel {_f(s['paper_style_fuel_kg'], 2)} kg.")
            continue
        if s["docked"] == 0:
            out.append(f"{cell}: paper median {p_time:g} s / {p_fuel:g} kg; ours: no run docked ({share}).")
            continue
        out.append(f"{cell}: median time ours {_f(s['time_median_s'], 1)} s vs paper {p_time:g} s "
                   f"(ratio {_f(_ratio(s['time_median_s'], p_time), 2)}); median fuel ours "
                   f"{_f(s['fuel_median_kg'], 2)} kg vs paper {p_fuel:g} kg "
                   f"(ratio {_f(_ratio(s['fuel_median_kg'], p_fuel), 2)}).")
        if s["paper_style_time_s"] is not None and math.isinf(s["paper_style_time_s"]):
            out.append(f"{cell}: paper reports a finite median, but ours is ∞ paper-style ({share}).")
    # the paper's qualitative statements that our numbers can be checked against (§I, §IV)
    a, b = pooled.get(("phase3", 2000.0)), pooled.get(("phase3", 3000.0))
    if a and b and a["success_rate"] is not None and b["success_rate"] is not None:
        rel = "lower than" if a["success_rate"] < b["success_rate"] else "not lower than"
        out.append(f"Paper (§IV): new-system success at 2000 deg/h lower than at 3000 deg/h. Ours: "
                   f"{_pct(a['success_rate'])} at 2000 is {rel} {_pct(b['success_rate'])} at 3000.")
    s = pooled.get(("phase3", 1000.0))
    if s and s["success_rate"] is not None:
        out.append(f"Paper (§I, §IV): new system reliable at 1000 deg/h. Ours: success {_success(s)}.")
    s = pooled.get(("phase2", 1000.0))
    if s and s["docked"]:
        out.append(f"Paper (§IV): old system at 1000 deg/h rarely docked with misalignment under 15°. Ours: median "
                   f"misalignment of docked runs {_f(s['misalignment_median_deg'], 1)}°.")
    for r in iv1_rows:
        ratios = [r["ratio_" + n] for n in ("x_sigma_m", "yz_sigma_m", "attitude_sigma_deg")]
        if any(x is not None for x in ratios):
            out.append(f"Table IV-1 at {_f(r['range_m'], 0)} m: ours / paper = x {_f(ratios[0], 2)}, "
                       f"y/z {_f(ratios[1], 2)}, attitude {_f(ratios[2], 2)}.")
    return out


def _section_failed(clean: list[dict[str, Any]]) -> list[str]:
    bad = [r for r in clean if r["status"] != "ok"]
    if not bad:
        return []
    lines = [f"## Failed and timed-out runs ({len(bad)})", ""]
    for r in bad[:MAX_FAILED_LISTED]:
        tail = (r["error"].strip().splitlines() or ["(no error text)"])[-1][:200]
        lines.append(f"- `{r['run_id'] or '?'}` {r['status']}: {tail}" + (f" — replay: `{r['replay']}`"
                                                                           if r["replay"] else ""))
    if len(bad) > MAX_FAILED_LISTED:
        lines.append(f"- … and {len(bad) - MAX_FAILED_LISTED} more (see results.jsonl)")
    return lines + [""]


# --------------------------------------------------------------------------------------------- builder
def build_report(out_dir: pathlib.Path) -> pathlib.Path:
    """Write ``out_dir/report.md`` and ``out_dir/figures/*.png`` for the campaign in ``out_dir``; return the path.

    Works on partial campaigns (missing cells, failed runs, missing trajectories, no table_iv1.json, no
    campaign.json) and says in the report what is missing. Raises ValueError when ``out_dir`` has no
    results.jsonl.
    """
    from . import figures  # matplotlib only when a report is built

    out_dir = pathlib.Path(out_dir)
    results_path = out_dir / "results.jsonl"
    if not results_path.is_file():
        raise ValueError(f"{out_dir} has no results.jsonl: not a campaign output directory (nothing to report)")
    rows, problems = load_results(results_path)
    clean = []
    for r in rows:
        c, why = clean_row(r)
        if c is None:
            problems.append(f"row skipped: {why}")
        else:
            clean.append(c)
    campaign = _load_json(out_dir / "campaign.json", problems)
    table = _load_table_iv1(out_dir / "table_iv1.json", problems)
    summary = summarise(clean)

    lines = _section_header(campaign, rows, out_dir, results_path)
    if not clean:
        lines += ["**results.jsonl holds no usable run yet.**", ""]
    lines += _section_completeness(campaign, clean, problems)
    lines += _section_table_iv2(summary)
    iv1_lines, iv1_rows = _section_table_iv1(table)
    lines += iv1_lines

    fig_dir = out_dir / "figures"
    made, notes = figures.build_figures(out_dir, clean, summary, fig_dir, paper=PAPER_TABLE_IV2)
    lines += ["## Figures", ""]
    if not made:
        lines += ["No figure could be drawn."]
    for title, path in made:
        lines += [f"### {title}", "", f"![{title}]({path.relative_to(out_dir).as_posix()})", ""]
    if notes:
        lines += ["Figure notes (what could not be drawn):", ""] + [f"- {n}" for n in notes] + [""]

    lines += ["## Differences from the paper", "",
              "Computed from the data above; no interpretation.", ""]
    lines += [f"- {d}" for d in differences(summary, iv1_rows)] + [""]
    lines += _section_failed(clean)
    report = out_dir / "report.md"
    report.write_text("\n".join(lines).rstrip() + "\n", encoding="utf-8")
    return report

"""The report's sections: each function returns the markdown lines of one part of ``report.md``.

Header (campaign parameters, machine, wall time), completeness against ``campaign.json``, Table IV-2 (pooled
and per tumble axis), Table IV-1, the computed differences from the paper (:func:`differences`) and the failed
runs. The wording of these lines is the report's text; the figures' section is written by :mod:`.build`.
"""
from __future__ import annotations

import datetime as dt
import math
import os
import pathlib
import platform
from typing import Any

import numpy as np

from .stats import POOLED, _num, _profile_key, _summarise_cell
from .tables import (
    PAPER_TABLE_IV2,
    PROFILE_LABEL,
    _f,
    _med_iqr,
    _paper_cell,
    _pct,
    _rate,
    _ratio,
    _stats_row,
    _success,
    _success_280,
    _table,
    table_iv1_rows,
)

MAX_FAILED_LISTED = 20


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
             "Paper values: project reading of Table IV-2 (OCR column groups swapped, docs/seed-digest.md §5). "
             "Counted as the report counted (its runs stopped at 280 s): **docked** means docked within 280 s, and "
             "ours are the median [25th, 75th percentile] over those runs; success within 280 s with its 95 % Wilson "
             "interval, then success at any time (our runs go on to the time limit). *Paper-style* median: over all "
             "completed runs with a run not docked within 280 s counted as ∞ (how the paper's ∞ entries arise). "
             "Fuel split: the guidance's commanded fuel for translation / attitude (medians). Hidden: time without a "
             "valid measurement of the aid (median over completed runs). Failed/timeout: software failures.", ""]
    others = sorted({s["axis"] for s in summary if s["axis"] not in (POOLED, "pitch", "yaw")})
    if others:
        lines += [f"Note: Table IV-2 is for pitch or yaw tumble; the pooled rows below also hold runs about "
                  f"{', '.join(others)} (see the per-axis table).", ""]
    pooled = {(s["profile"], s["rate_deg_h"]): s for s in summary if s["axis"] == POOLED}
    keys = sorted(set(pooled) | set(PAPER_TABLE_IV2), key=lambda k: (_profile_key(k[0]), k[1]))
    header = ["system", "rate (deg/h)", "paper time (s)", "ours time (s)", "paper fuel (kg)", "ours fuel (kg)",
              "docked ≤ 280 s [95 % CI]", "docked any time", "crashed", "misalign. (deg)",
              "fuel transl. / att. (kg)", "hidden (s)", "paper-style time / fuel", "failed/timeout"]
    rows = []
    for key in keys:
        paper = PAPER_TABLE_IV2.get(key)
        label = PROFILE_LABEL.get(key[0], key[0])
        base = [label, _rate(key[1]), _paper_cell(paper[0] if paper else None, 0)]
        s = pooled.get(key)
        if s is None:
            rows.append(base[:3] + ["no runs", _paper_cell(paper[1] if paper else None, 1)] + ["no runs"] * 9)
            continue
        rows.append(base + [
            _med_iqr(s["time_280_median_s"], s["time_280_p25_s"], s["time_280_p75_s"], 1),
            _paper_cell(paper[1] if paper else None, 1),
            _med_iqr(s["fuel_280_median_kg"], s["fuel_280_p25_kg"], s["fuel_280_p75_kg"], 2),
            _success_280(s),
            f"{s['docked']}/{s['completed']} ({_pct(s['success_rate'])})",
            str(s["crashed"]),
            _med_iqr(s["misalignment_280_median_deg"], s["misalignment_280_p25_deg"], s["misalignment_280_p75_deg"],
                     1),
            f"{_f(s['fuel_translation_median_kg'], 2)} / {_f(s['fuel_attitude_median_kg'], 2)}",
            _f(s["time_hidden_median_s"], 0),
            f"{_f(s['paper_style_time_s'], 1)} / {_f(s['paper_style_fuel_kg'], 2)}",
            f"{s['failed']}/{s['timeout']}",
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


def _section_ablation(rows: list[dict[str, Any]]) -> list[str]:
    """The ablation table (issue 13 §4): each variant of a profile (``avrd_common.profile.VARIANTS``) next to the
    profile itself, per rate and over all rates: docked within 280 s and the change against the profile (the runs
    are paired: same seeds and starts), the median time and fuel of those dockings, crashes — the cell statistics
    of Table IV-2 (:func:`.stats._summarise_cell`). Empty when the campaign has no variant with its profile."""
    from avrd_common.profile import VARIANTS

    have = {str(r.get("profile")) for r in rows if r.get("status") == "ok"}
    variants = [v for v, (base, _sets) in VARIANTS.items() if v in have and base in have]
    if not variants:
        return []

    def cell(profile: str, rate: float | None) -> dict[str, Any]:
        runs = [r for r in rows if r.get("profile") == profile and (rate is None or r.get("rate_deg_h") == rate)]
        return _summarise_cell(profile, POOLED, rate if rate is not None else float("nan"), runs)

    lines = ["## Ablation: what each addition buys", "",
             "Each variant is its profile with one addition switched back to Phase 3's (the overrides in the second "
             "column), flown on the same seeds and initial phases as the profile's own runs. Δ: docked within 280 s, "
             "variant minus profile. Times and fuel: medians of the runs docked within 280 s.", ""]
    header = ["system", "switched off", "rate (deg/h)", "docked ≤ 280 s", "Δ", "time (s)", "fuel (kg)", "crashed"]
    body = []
    rates: list[float | None] = [*sorted({float(r["rate_deg_h"]) for r in rows if r.get("profile") in have}), None]
    for base in dict.fromkeys(VARIANTS[v][0] for v in variants):
        for rate in rates:
            b = cell(base, rate)
            if b["completed"] == 0:
                continue
            label = "all" if rate is None else _rate(rate)
            body.append([PROFILE_LABEL.get(base, base), "—", label, f"{b['docked_280']}/{b['completed']}", "",
                         _f(b["time_280_median_s"], 1), _f(b["fuel_280_median_kg"], 2), str(b["crashed"])])
            for v in variants:
                s = cell(v, rate) if VARIANTS[v][0] == base else None
                if s is None or s["completed"] == 0:
                    continue
                delta = f"{100.0 * (s['success_280'] - b['success_280']):+.0f} pp"
                body.append([v, ", ".join(VARIANTS[v][1]), label, f"{s['docked_280']}/{s['completed']}", delta,
                             _f(s["time_280_median_s"], 1), _f(s["fuel_280_median_kg"], 2), str(s["crashed"])])
    return lines + _table(header, body) + [""]

"""Build ``report.md`` and its figures from a campaign directory: read the files, summarise, write the sections.

Reads a campaign directory written by the campaign runner (``campaign.json``, ``results.jsonl``, ``traj/*.npz``,
optional ``table_iv1.json``; formats in the project's "Shared formats") and writes ``report.md`` plus PNG figures
(:mod:`avrd_bringup.report.figures`). Pure Python (numpy, matplotlib); no ROS.

Choices:

* Rows whose ``run_id`` repeats (a resumed campaign) keep the last line; unreadable lines (e.g. a line
  being appended while we read) are skipped and reported.
"""
from __future__ import annotations

import json
import pathlib
from typing import Any

from .sections import (
    _section_ablation,
    _section_completeness,
    _section_failed,
    _section_header,
    _section_table_iv1,
    _section_table_iv2,
    differences,
)
from .stats import clean_row, summarise
from .tables import PAPER_TABLE_IV2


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
    lines += _section_ablation(clean)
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

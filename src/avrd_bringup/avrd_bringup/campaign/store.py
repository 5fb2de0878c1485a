"""The campaign directory's files: ``results.jsonl`` (read, repair, one JSON line per row) and ``campaign.json``.

Choices where nothing else decides:

* A truncated last line of ``results.jsonl`` (a crash mid-write) is cut off before appending, so the file
  stays one valid JSON object per line; complete lines are never rewritten. Other unreadable lines are
  ignored. A restart must use the same ``campaign_seed``, ``time_limit_s``, engine and scenario as the
  directory's ``campaign.json`` (otherwise its run_ids would mean other runs); the grid may grow.
* ``campaign.json`` is rewritten at each (re)start (``resumed``, ``skipped_runs``) and at the end.
* Numbers in a row are finite floats or null (:func:`_clean`); ``results.jsonl`` holds no NaN.
"""
from __future__ import annotations

import json
import math
import os
import pathlib
from typing import Any

from .plan import CampaignInputError

RESULTS, CAMPAIGN = "results.jsonl", "campaign.json"


def _clean(x: Any) -> float | None:
    """A finite float, or None for anything else (null, text that is not a number, NaN, ±inf)."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


# --- the results file --------------------------------------------------------------------------------
def read_results(path: pathlib.Path | str) -> list[dict[str, Any]]:
    """Rows of a results.jsonl, in file order; unreadable lines (a crash's truncated tail) are skipped."""
    path = pathlib.Path(path)
    if not path.is_file():
        return []
    rows = []
    for line in path.read_text(errors="replace").splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(row, dict) and isinstance(row.get("run_id"), str):
            rows.append(row)
    return rows


def repair_results(path: pathlib.Path) -> None:
    """Make the file end with a newline: cut an incomplete last line, or finish a complete one."""
    if not path.is_file() or path.stat().st_size == 0:
        return
    data = path.read_bytes()
    if data.endswith(b"\n"):
        return
    cut = data.rfind(b"\n") + 1
    try:
        json.loads(data[cut:])
        with open(path, "ab") as fh:
            fh.write(b"\n")
    except ValueError:
        with open(path, "r+b") as fh:
            fh.truncate(cut)


def _json_line(row: dict[str, Any]) -> str:
    return json.dumps(row, allow_nan=False, default=lambda o: o.item() if hasattr(o, "item") else str(o)) + "\n"


# --- campaign.json -------------------------------------------------------------------------------------
def _write_json(path: pathlib.Path, data: dict[str, Any]) -> None:
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(data, indent=2) + "\n")
    os.replace(tmp, path)


def _check_same_campaign(path: pathlib.Path, want: dict[str, Any]) -> None:
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError):
        return  # unreadable: the driver rewrites it
    for key, value in want.items():
        if key in old and old[key] != value:
            raise CampaignInputError(f"out_dir: {path.parent} holds a campaign with {key}={old[key]!r} "
                                     f"(this one: {value!r}); use a new directory")

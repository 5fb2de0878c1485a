"""The paper's values and the report's markdown: Table IV-1/IV-2 as printed, cell formatting, table rows.

What is compared (MCR-84-502 §IV):

* **Table IV-2** "Comparison of Fuel Use and Time of Flight for Old and New Systems": median time and median fuel
  per pitch/yaw tumble rate. The project reads the OCR's column groups as swapped (docs/seed-digest.md §5,
  "Project reading"): new (Phase 3) 1000: 192 s / 28.4 kg, 2000: 279 s / 54.7 kg, 3000: 201 s / 27.2 kg,
  4000: 201 s / 31.2 kg; old (Phase 2) 1000: 227 s / 53.9 kg and "∞*" (no chance of docking within 280 s,
  simulation terminated) at 2000-4000 deg/h.
* **Table IV-1** "Measurement Errors" (from ``table_iv1.json``, the output of ``./avrd measure-errors --json``).
"""
from __future__ import annotations

import math
from typing import Any

from .stats import INF, _num

PROFILE_LABEL = {"phase2": "old (Phase 2)", "phase3": "new (Phase 3)", "modern": "modern (Phase 3 improved)"}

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

PAPER_TABLE_IV1 = {10.0: (0.141, 0.100, 0.362), 25.0: (0.318, 0.0964, 0.628), 50.0: (1.76, 0.303, 0.941),
                   100.0: (9.80, 0.970, 1.85), 286.0: (117.0, 6.32, 9.33)}
"""Table IV-1 verbatim: range m → (x 1σ m, y/z 1σ m, attitude 1σ deg), broadcast camera."""


# --------------------------------------------------------------------------------------------- Table IV-1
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


def _success_280(s: dict[str, Any]) -> str:
    if s.get("success_280") is None:
        return "—"
    return f"{s['docked_280']}/{s['completed']} {_pct(s['success_280'])} [{_pct(s['success_280_lo'])}, " \
           f"{_pct(s['success_280_hi'])}]"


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

"""``./avrd batch``: seeded runs one after another over rates × axes; success, median time and fuel per cell.

The quick, no-Dask sibling of ``./avrd campaign``: same seeds (``derive_seed(seed, profile, axis, rate, k)``),
the same per-cell summary (avrd_bringup.campaign.summary), either engine.
"""
from __future__ import annotations

import tempfile
from collections.abc import Callable, Sequence
from typing import Any

from avrd_common.seeds import derive_seed

from ..campaign.summary import cell_statistics
from ..scenario import Scenario


def run_batch(cells: Sequence[tuple[str, float, int, Scenario]], engine: str = "graph",
              progress: Callable[[list[dict[str, Any]], int], None] | None = None) -> list[dict[str, Any]]:
    """Run each (axis, rate, index, scenario); one row per run (profile, axis, rate, seed, outcome, metrics)."""
    from .. import pipeline, runner

    rows: list[dict[str, Any]] = []
    for axis, rate, k, sc in cells:
        if engine == "pure":
            r = pipeline.run_pure(sc)
        else:
            with tempfile.TemporaryDirectory() as tmp:
                r = runner.run(sc, mode="single", bag_dir=f"{tmp}/bag")
        rows.append({"profile": sc.profile, "axis": axis, "rate_deg_h": rate, "index": k, "seed": sc.seed,
                     "outcome": r.outcome.value, "sim_time_s": r.sim_time_s, "fuel_used_kg": r.fuel_used_kg,
                     "misalignment_deg": r.misalignment_deg})
        if progress:
            progress(rows, len(cells))
    return rows


def batch_seed(base_seed: int, profile: str, axis: str, rate: float, k: int) -> int:
    return derive_seed(base_seed, profile, axis, rate, k)


def summarise(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per (profile, axis, rate): runs, docked, success rate, crashed, median time/fuel of docked runs, outcomes."""
    return cell_statistics(rows)

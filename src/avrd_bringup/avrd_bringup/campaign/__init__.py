"""``./avrd campaign``: many dockings over a grid (profile × tumble axis × tumble rate × index), run on Dask.

The report's own results are Monte Carlo sets of DOCK runs over target tumble rates and axes (Phase 2 vs
Phase 3 systems, MCR-84-502 §III–IV); this package runs such a set and records it so another tool can
tabulate it (:mod:`avrd_bringup.report`). One job per module:

* :mod:`.plan` — the grid of runs (:class:`RunSpec`, run ids, seeds) and the checks of the input;
* :mod:`.task` — one run inside a Dask worker: scenario, docking, trajectory file, one results row;
* :mod:`.store` — ``results.jsonl`` (read, repair, append) and ``campaign.json``;
* :mod:`.driver` — :func:`run_campaign`: plan, run the missing runs on Dask, append each row as it completes;
* :mod:`.summary` — per-cell statistics, the docked/total table, worker memory;
* :mod:`.cli` — the ``./avrd campaign`` options and command.
"""
from __future__ import annotations

from .cli import add_arguments, main
from .driver import run_campaign, throughput
from .plan import AXES, ENGINES, PROFILES, CampaignInputError, RunSpec, num_text, plan, run_id
from .store import read_results, repair_results
from .summary import cell_summary, memory_profile
from .task import RunTimeout, execute

__all__ = ["AXES", "ENGINES", "PROFILES", "CampaignInputError", "RunSpec", "RunTimeout", "add_arguments",
           "cell_summary", "execute", "main", "memory_profile", "num_text", "plan", "read_results",
           "repair_results", "run_campaign", "run_id", "throughput"]

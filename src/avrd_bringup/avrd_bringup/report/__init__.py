"""The campaign report (issue 6): our Monte-Carlo campaign next to MCR-84-502 §IV, as ``report.md`` and PNGs.

``./avrd report DIR`` (and the end of ``./avrd campaign``) calls :func:`build_report`. One job per module:

* :mod:`.stats` — results rows cleaned and summarised per cell (success, Wilson interval, medians, paper-style);
* :mod:`.tables` — the paper's Table IV-1/IV-2 values and the markdown formatting of cells and tables;
* :mod:`.sections` — the report's sections and the computed differences from the paper;
* :mod:`.figures` — the PNG figures (matplotlib; imported only when a report is built);
* :mod:`.build` — read a campaign directory and write ``report.md`` with its figures.
"""
from __future__ import annotations

from avrd_common.stats import wilson_interval

from .build import build_report
from .stats import POOLED, clean_row, summarise
from .tables import PAPER_TABLE_IV2

__all__ = ["PAPER_TABLE_IV2", "POOLED", "build_report", "clean_row", "summarise", "wilson_interval"]

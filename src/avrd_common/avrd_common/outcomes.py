"""How a run ended: the one vocabulary of outcomes, used by the sim, the runner, campaigns, reports and figures.

The report's outcomes (MCR-84-502 §IV; docs/seed-digest.md §1): docked (with the misalignment at docking),
crashed into the target, the target lost from the field of view for too long, fuel exhausted, and the time
limit (Table IV-2 stopped its runs at 280 s). ``aborted`` is ours: the run could not be carried out (a node
died or stopped answering, Ctrl-C); it says nothing about the docking system.
"""
from __future__ import annotations

from enum import StrEnum


class Outcome(StrEnum):
    """The end of a run. A ``str`` subclass: JSON, YAML and message fields carry the plain value."""

    DOCKED = "docked"
    CRASHED = "crashed"
    FUEL_EXHAUSTED = "fuel_exhausted"
    TIME_LIMIT = "time_limit"
    TARGET_LOST = "target_lost"
    ABORTED = "aborted"

    @classmethod
    def parse(cls, value: object) -> Outcome | None:
        """The member for ``value`` (a member or its string), None for anything else (no outcome yet)."""
        try:
            return cls(value)  # type: ignore[arg-type]
        except ValueError:
            return None

    @property
    def is_physical(self) -> bool:
        """True for the outcomes of the docking itself (everything but ``aborted``)."""
        return self is not Outcome.ABORTED


TRUTH_OUTCOMES: tuple[Outcome, ...] = (Outcome.DOCKED, Outcome.CRASHED, Outcome.FUEL_EXHAUSTED, Outcome.TIME_LIMIT)
"""The outcomes the truth model detects by itself (the others are decided outside it)."""

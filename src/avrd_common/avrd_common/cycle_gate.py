"""Lockstep input gate: a stage runs cycle k only when all of cycle k's inputs are in, and cycles run in order.

Why: messages on different topics may be delivered in any order (one executor or many processes); gating by
the cycle number each message carries makes every node see exactly the same inputs in the same order, so
the same scenario and seed give the same run in one process or many.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from typing import Any


class CycleGate:
    """Collects named inputs per cycle and calls ``on_ready(cycle, inputs)`` in cycle order."""

    def __init__(self, required: Iterable[str], on_ready: Callable[[int, dict[str, Any]], None], first_cycle: int = 0):
        self.required = frozenset(required)
        self._on_ready = on_ready
        self.next_cycle = first_cycle
        self._pending: dict[int, dict[str, Any]] = {}
        self.stale = 0  # inputs for cycles already run (duplicates, late arrivals): dropped and counted
        self.busy_s = 0.0  # wall time spent in on_ready (the stage's work per cycle, for ./avrd bench)

    def put(self, name: str, cycle: int, value: Any) -> None:
        if name not in self.required:
            raise KeyError(f"{name!r} is not an input of this gate ({sorted(self.required)})")
        if cycle < self.next_cycle:
            self.stale += 1
            return
        self._pending.setdefault(cycle, {})[name] = value
        while self.required <= self._pending.get(self.next_cycle, {}).keys():
            inputs = self._pending.pop(self.next_cycle)
            cycle_now = self.next_cycle
            self.next_cycle += 1
            started = time.perf_counter()
            self._on_ready(cycle_now, inputs)
            self.busy_s += time.perf_counter() - started

    def missing(self) -> set[str]:
        """Inputs of the next cycle still awaited (for a clear 'who did not answer' message)."""
        return set(self.required - self._pending.get(self.next_cycle, {}).keys())

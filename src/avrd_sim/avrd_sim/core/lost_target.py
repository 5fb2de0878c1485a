"""The report's "target lost from the field of view for too long to recover" as an outcome.

The truth model cannot see it (it is about the camera), so the sim node and the no-ROS pipeline feed this
monitor with each cycle's measurement validity; a run whose measurements have all been invalid for longer
than ``limit_s`` ends with outcome ``target_lost`` (0 disables the check).
"""
from __future__ import annotations


class LostTargetMonitor:
    def __init__(self, limit_s: float) -> None:
        self.limit_s = float(limit_s)
        self._last_valid_t: float | None = None
        self._first_t: float | None = None

    def update(self, t: float, valid: bool) -> bool:
        """Record cycle ``t``'s measurement; True when the target counts as lost."""
        if self._first_t is None:
            self._first_t = t
        if valid:
            self._last_valid_t = t
        if self.limit_s <= 0.0:
            return False
        since = self._last_valid_t if self._last_valid_t is not None else self._first_t
        return t - since > self.limit_s

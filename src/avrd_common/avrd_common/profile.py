"""What a profile (the report's "old" Phase 2 or "new" Phase 3 system) changes, in one place.

A profile is a set of scenario defaults: the same nodes run both. ``PROFILE_DEFAULTS`` are merged *under*
the scenario's own values, so an explicit setting always wins.
"""
from __future__ import annotations

from typing import Any

from . import constants as c

PROFILE_DEFAULTS: dict[str, dict[str, Any]] = {
    # new system: broadcast camera, 2.25:1 thrusters, attitude filter, anticipating guidance (§I, §III)
    "phase3": {"vision": {"camera": "broadcast"}},
    # old system: 128-line camera, 8:1 fore/aft to side thrust, no target-attitude filter (§II, §III.D-E)
    "phase2": {
        "vision": {"camera": "line128"},
        "chase": {"side_thrust_n": c.SIDE_THRUST_PHASE2},
        "estimation": {"attitude": {"enabled": False}},
    },
}
PROFILES: tuple[str, ...] = tuple(PROFILE_DEFAULTS)

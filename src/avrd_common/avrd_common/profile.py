"""What a profile (the report's "old" Phase 2 or "new" Phase 3 system) changes, in one place.

A profile is a scenario setting: the same nodes run both. ``PROFILE_DEFAULTS`` are merged *under* the
scenario's own values, so an explicit setting always wins.
"""
from __future__ import annotations

from typing import Any

from . import constants as c
from .geometry import ThrusterLayout, thruster_layout

PROFILE_DEFAULTS: dict[str, dict[str, Any]] = {
    # new system: broadcast camera, 2.25:1 thrusters, attitude filter, anticipating guidance (§I, §III)
    "phase3": {"vision": {"camera": "broadcast"}},
    # old system: 128-line camera, 8:1 fore/aft to side thrust, no attitude filter (§II, §III.D-E)
    "phase2": {"vision": {"camera": "line128"}},
}


def has_attitude_filter(profile: str) -> bool:
    """Phase 2 had no target-attitude filter: guidance used the raw measured attitude (§II)."""
    return profile != "phase2"


def side_thrust(scenario: dict[str, Any]) -> float:
    explicit = scenario.get("chase", {}).get("side_thrust_n")
    if explicit is not None:
        return float(explicit)
    return c.SIDE_THRUST_PHASE2 if scenario.get("profile") == "phase2" else c.SIDE_THRUST_PHASE3


def layout_for(scenario: dict[str, Any]) -> ThrusterLayout:
    axial = float(scenario.get("chase", {}).get("axial_thrust_n", c.AXIAL_THRUST))
    return thruster_layout(side_thrust(scenario), axial)

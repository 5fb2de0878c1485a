"""Build the two filter stages from a validated scenario mapping (nodes and the no-ROS pipeline share this)."""
from __future__ import annotations

from typing import Any

from avrd_common import constants as c
from avrd_common.profile import layout_for
from avrd_common.schema import build

from .config import EstimationConfig
from .core.attitude_filter import AttitudeFilterStage
from .core.position_filter import PositionFilterStage


def estimation_config(scenario: dict[str, Any]) -> EstimationConfig:
    return build(EstimationConfig, scenario.get("estimation"), "estimation")


def make_position_filter(scenario: dict[str, Any], t0: float) -> PositionFilterStage:
    fuel = float(scenario.get("chase", {}).get("fuel_kg", c.INITIAL_FUEL))
    return PositionFilterStage(estimation_config(scenario).position, layout_for(scenario), c.EMPTY_MASS + fuel, t0)


def make_attitude_filter(scenario: dict[str, Any], t0: float) -> AttitudeFilterStage:
    return AttitudeFilterStage(estimation_config(scenario).attitude, t0)

"""Build the two filter stages from a validated scenario mapping (nodes and the no-ROS pipeline share this)."""

from __future__ import annotations

import dataclasses
from typing import Any

from avrd_common import constants as c
from avrd_common.profile import layout_for
from avrd_common.schema import build
from avrd_sim.config import ChaseConfig

from .config import EstimationConfig
from .core.attitude_filter import AttitudeFilterStage
from .core.position_filter import PositionFilterStage


def estimation_config(scenario: dict[str, Any]) -> EstimationConfig:
    return build(EstimationConfig, scenario.get("estimation"), "estimation")


def make_position_filter(scenario: dict[str, Any], t0: float) -> PositionFilterStage:
    chase = build(ChaseConfig, scenario.get("chase"), "chase")
    config = estimation_config(scenario).position
    if config.initial_from_scenario:
        # INIPAR: STATE = RANFN(ESTATE, sqrt(P)), so the scenario's start distribution *is* ESTATE and P
        config = dataclasses.replace(
            config,
            initial_state=tuple(chase.initial_position_m) + tuple(chase.initial_velocity_mps),
            initial_cov_diag=tuple(
                max(s * s, 1e-6) for s in chase.initial_position_sigma_m + chase.initial_velocity_sigma_mps
            ),
        )
    return PositionFilterStage(config, layout_for(scenario), c.EMPTY_MASS + chase.fuel_kg, t0)


def make_attitude_filter(scenario: dict[str, Any], t0: float) -> AttitudeFilterStage:
    return AttitudeFilterStage(estimation_config(scenario).attitude, t0)

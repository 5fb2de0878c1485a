"""Build the truth model from a validated scenario mapping (shared by the sim node and the no-ROS pipeline)."""
from __future__ import annotations

from typing import Any

from avrd_common.geometry import Geometry
from avrd_common.profile import layout_for
from avrd_common.schema import build
from avrd_common.seeds import derive_seed

from .config import ChaseConfig, ImuConfig, TargetConfig
from .core.truth import TruthModel


def make_truth(scenario: dict[str, Any]) -> TruthModel:
    run = scenario.get("run", {})
    return TruthModel(
        build(TargetConfig, scenario.get("target"), "target"),
        build(ChaseConfig, scenario.get("chase"), "chase"),
        build(ImuConfig, scenario.get("imu"), "imu"),
        layout_for(scenario),
        Geometry(),
        seed=derive_seed(scenario.get("seed", 0), "truth"),
        step=float(run.get("integration_step_s", 1.0 / 30.0)),
        time_limit=float(run.get("time_limit_s", 600.0)),
        docking_radius=float(run.get("docking_radius_m", 0.4)),
    )

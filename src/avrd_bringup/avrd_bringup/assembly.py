"""Build every stage of a run from the scenario: the one place where sections meet (the wiring of a run).

Each package builds its own stage from its own typed sections (``avrd_sim.stage``, ``avrd_vision.stage``,
``avrd_estimation.stage``, ``avrd_guidance.stage``), so the ROS nodes build exactly the same objects from
the scenario parameter; what crosses sections (the flight software's model of the vehicle, the filter's start
distribution) is filled by :func:`avrd_bringup.scenario.assemble` first.
"""
from __future__ import annotations

from dataclasses import dataclass

from avrd_common.aids import resolve_aids
from avrd_common.wiring import Wiring
from avrd_estimation.core.attitude_filter import AttitudeFilterStage
from avrd_estimation.core.position_filter import PositionFilterStage
from avrd_estimation.stage import make_attitude_filter, make_position_filter
from avrd_guidance.core.guidance import PaperGuidance
from avrd_guidance.core.oracle import OracleGuidance
from avrd_guidance.stage import make_guidance
from avrd_sim.core.sim_stage import SimStage
from avrd_sim.stage import make_sim
from avrd_vision.core.pipeline import VisionStage
from avrd_vision.stage import make_vision

from .scenario import Scenario, assemble


@dataclass
class Stages:
    """The stages of one run, built and reset."""

    wiring: Wiring
    sim: SimStage
    vision: VisionStage
    position_filter: PositionFilterStage
    attitude_filter: AttitudeFilterStage | None
    guidance: PaperGuidance | OracleGuidance

    def reset(self) -> None:
        for stage in (self.sim, self.vision, self.position_filter, self.attitude_filter, self.guidance):
            if stage is not None:
                stage.reset()


def node_parameter(scenario: Scenario) -> dict:
    """The assembled scenario as the plain mapping every node takes (its one ``scenario`` parameter)."""
    return assemble(scenario).as_dict()


def build_stages(scenario: Scenario) -> Stages:
    sc = assemble(scenario)
    aids = resolve_aids(sc.target.aid_set, sc.target.aids)
    wiring = Wiring.of(sc.as_dict())
    return Stages(
        wiring=wiring,
        sim=make_sim(sc.target, sc.chase, sc.imu, sc.run, sc.seed, faults=sc.faults, sensors=sc.sensors),
        vision=make_vision(sc.vision, sc.run, sc.seed, faults=sc.faults, aids=aids),
        position_filter=make_position_filter(sc.estimation),
        attitude_filter=make_attitude_filter(sc.estimation.attitude) if wiring.attitude_filter else None,
        guidance=make_guidance(sc.guidance, sc.guidance_mode, sc.profile, aids),
    )

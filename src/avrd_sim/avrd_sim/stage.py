"""Build the truth stage from its typed scenario sections (the sim node and the scenario layer share this)."""
from __future__ import annotations

from avrd_common.faults import FaultsConfig
from avrd_common.geometry import Geometry
from avrd_common.run_config import RunConfig
from avrd_common.seeds import derive_seed

from .config import ChaseConfig, ImuConfig, TargetConfig, thruster_layout_of
from .core.sim_stage import SimStage
from .core.truth import TruthModel


def make_sim(target: TargetConfig, chase: ChaseConfig, imu: ImuConfig, run: RunConfig, seed: int, *,
             faults: FaultsConfig | None = None) -> SimStage:
    """``faults``: the scenario's faults section (None: no faults)."""
    truth = TruthModel(target, chase, imu, thruster_layout_of(chase), Geometry(), seed=derive_seed(seed, "truth"),
                       step=run.integration_step_s, time_limit=run.time_limit_s,
                       docking_radius=run.docking_radius_m, faults=faults)
    return SimStage(truth, run.lost_target_after_s)

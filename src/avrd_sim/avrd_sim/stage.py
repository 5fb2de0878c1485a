"""Build the truth stage from its typed scenario sections (the sim node and the scenario layer share this)."""
from __future__ import annotations

from avrd_common.faults import FaultsConfig
from avrd_common.geometry import Geometry
from avrd_common.run_config import RunConfig
from avrd_common.seeds import derive_seed

from .config import ChaseConfig, ImuConfig, SensorsConfig, TargetConfig, thruster_layout_of
from .core.aux_sensors import Accelerometer, RfSensor
from .core.sim_stage import SimStage
from .core.truth import TruthModel


def make_sim(target: TargetConfig, chase: ChaseConfig, imu: ImuConfig, run: RunConfig, seed: int, *,
             faults: FaultsConfig | None = None, sensors: SensorsConfig | None = None) -> SimStage:
    """``faults``: the scenario's faults section (None: no faults); ``sensors``: the auxiliary sensors (None: off).
    Each sensor's stream is its own (``derive_seed(seed, "rf")``, ``derive_seed(seed, "accelerometer")``)."""
    sensors = sensors if sensors is not None else SensorsConfig()
    truth = TruthModel(target, chase, imu, thruster_layout_of(chase), Geometry(), seed=derive_seed(seed, "truth"),
                       step=run.integration_step_s, time_limit=run.time_limit_s,
                       docking_radius=run.docking_radius_m, faults=faults,
                       accelerometer=sensors.accelerometer.enabled)
    rf = RfSensor(sensors.rf, derive_seed(seed, "rf")) if sensors.rf.enabled else None
    accel = (Accelerometer(sensors.accelerometer, derive_seed(seed, "accelerometer"))
             if sensors.accelerometer.enabled else None)
    return SimStage(truth, run.lost_target_after_s, rf, accel)

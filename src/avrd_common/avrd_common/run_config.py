"""The ``run`` section of the scenario: how a run is driven (limits, timeouts, recording), not physics.

Here rather than in the scenario layer because the sim and vision nodes read it too (time limit, docking
radius, image cadence); validated like every section (avrd_common.schema).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from . import constants as c


@dataclass(frozen=True)
class RunConfig:
    """How the run is driven (not physics)."""

    time_limit_s: float = field(
        default=600.0, metadata={"min": 1.0, "doc": "sim time after which the run ends (time_limit)"}
    )
    integration_step_s: float = field(
        default=c.FLASH_DT, metadata={"min": 1e-4, "max": c.FLASH_DT, "doc": "RK4 step of the truth model, s"}
    )
    docking_radius_m: float = field(
        default=c.DOCKING_RADIUS, metadata={"min": 0.01, "doc": "DOKRAD: fixture tips this close = docked"}
    )
    node_timeout_s: float = field(
        default=5.0, metadata={"min": 0.1, "doc": "wall time a node may take to answer a cycle"}
    )
    discovery_timeout_s: float = field(
        default=30.0, metadata={"min": 1.0, "doc": "wall time allowed for the graph to match"}
    )
    lost_target_after_s: float = field(
        default=400.0,
        metadata={
            "min": 0.0,
            "doc": "end as target_lost after this long (sim s) without a valid measurement (0: never)",
        },
    )
    image_every_cycles: int = field(
        default=10, metadata={"min": 0, "doc": "record a camera image every N cycles (0: never)"}
    )

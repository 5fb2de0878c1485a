"""Build the vision stage from its typed scenario sections (the vision node and the scenario layer share this)."""
from __future__ import annotations

from avrd_common.geometry import Geometry
from avrd_common.run_config import RunConfig
from avrd_common.seeds import derive_seed

from .config import VisionConfig
from .core.pipeline import VisionStage


def make_vision(vision: VisionConfig, run: RunConfig, seed: int) -> VisionStage:
    return VisionStage(vision, Geometry(), derive_seed(seed, "vision"), run.image_every_cycles)

"""Build the vision stage from its typed scenario sections (the vision node and the scenario layer share this)."""
from __future__ import annotations

from avrd_common.aids import AidSpec
from avrd_common.faults import FaultsConfig
from avrd_common.geometry import Geometry
from avrd_common.run_config import RunConfig
from avrd_common.seeds import derive_seed

from .config import VisionConfig
from .core.pipeline import VisionStage


def make_vision(vision: VisionConfig, run: RunConfig, seed: int, *, faults: FaultsConfig | None = None,
                aids: tuple[AidSpec, ...] = ()) -> VisionStage:
    """``faults``: the scenario's faults section (the camera's and the aid's; None: no faults); ``aids``: the target's
    docking aids (``avrd_common.aids.aids_of(scenario["target"])``; empty: the docking-face aid alone)."""
    return VisionStage(vision, Geometry(), derive_seed(seed, "vision"), run.image_every_cycles, faults=faults,
                       aids=aids)

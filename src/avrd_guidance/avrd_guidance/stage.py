"""Build the guidance stage from its typed scenario section (the guidance node and the scenario layer share this)."""
from __future__ import annotations

from typing import Literal

from avrd_common.geometry import Geometry

from .config import GuidanceConfig
from .core.guidance import PaperGuidance
from .core.oracle import OracleGuidance


def make_guidance(guidance: GuidanceConfig, mode: Literal["paper", "oracle"],
                  profile: Literal["phase3", "phase2"]) -> PaperGuidance | OracleGuidance:
    """OracleGuidance (truth-fed) or PaperGuidance (estimate-fed), per the scenario's ``guidance_mode``."""
    if mode == "oracle":
        return OracleGuidance(guidance, Geometry())
    return PaperGuidance(guidance, profile, Geometry())

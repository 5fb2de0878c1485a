"""Build the guidance stage from its typed scenario section (the guidance node and the scenario layer share this)."""
from __future__ import annotations

from typing import Literal

from avrd_common.geometry import Geometry
from avrd_common.profile import guidance_system

from .config import GuidanceConfig
from .core.guidance import PaperGuidance
from .core.oracle import OracleGuidance


def make_guidance(guidance: GuidanceConfig, mode: Literal["paper", "oracle"],
                  profile: str) -> PaperGuidance | OracleGuidance:
    """OracleGuidance (truth-fed) or PaperGuidance (estimate-fed), per the scenario's ``guidance_mode``; the
    profile's guidance law (``modern`` flies the Phase 3 one: avrd_common.profile.GUIDANCE_SYSTEM)."""
    if mode == "oracle":
        return OracleGuidance(guidance, Geometry())
    return PaperGuidance(guidance, guidance_system(profile), Geometry())

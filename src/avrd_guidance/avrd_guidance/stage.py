"""Build the guidance stage from its typed scenario section (the guidance node and the scenario layer share this)."""
from __future__ import annotations

from typing import Literal

from avrd_common.aids import AidSpec, aid_geometries
from avrd_common.geometry import Geometry
from avrd_common.profile import guidance_system

from .config import GuidanceConfig
from .core.guidance import PaperGuidance
from .core.oracle import OracleGuidance


def make_guidance(guidance: GuidanceConfig, mode: Literal["paper", "oracle"],
                  profile: str, aids: tuple[AidSpec, ...] = ()) -> PaperGuidance | OracleGuidance:
    """OracleGuidance (truth-fed) or PaperGuidance (estimate-fed), per the scenario's ``guidance_mode``; the
    profile's guidance law (``modern`` flies the Phase 3 one: avrd_common.profile.GUIDANCE_SYSTEM). ``aids``: the
    target's docking aids (the centring law centres the one measured; empty: the docking-face aid alone)."""
    if mode == "oracle":
        return OracleGuidance(guidance, Geometry())
    g = Geometry()
    return PaperGuidance(guidance, guidance_system(profile), g, aid_geometries(g, aids) if aids else None)

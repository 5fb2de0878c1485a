"""Build the guidance stage from a validated scenario mapping (node and no-ROS pipeline share this)."""
from __future__ import annotations

from typing import Any

from avrd_common.geometry import Geometry
from avrd_common.profile import layout_for
from avrd_common.schema import build

from .config import GuidanceConfig


def guidance_config(scenario: dict[str, Any]) -> GuidanceConfig:
    return build(GuidanceConfig, scenario.get("guidance"), "guidance")


def make_guidance(scenario: dict[str, Any]):
    """OracleGuidance (truth-fed) or PaperGuidance (estimate-fed), per ``guidance_mode``."""
    config = guidance_config(scenario)
    if scenario.get("guidance_mode") == "oracle":
        from .core.oracle import OracleGuidance

        return OracleGuidance(config, layout_for(scenario), Geometry())
    from .core.guidance import PaperGuidance

    return PaperGuidance(config, scenario.get("profile", "phase3"), layout_for(scenario), Geometry())

"""Build the two filter stages from their typed scenario sections (the filter nodes and the scenario layer share this).

The filters' model of the vehicle (initial mass, thruster forces) and their start distribution are
estimation-owned keys (``estimation.vehicle``, ``estimation.position.initial_*``); the scenario layer fills
them from the truth's chase section when they are left unset, so nothing here reads the truth package.
"""
from __future__ import annotations

from .config import AttitudeFilterConfig, EstimationConfig
from .core.attitude_filter import AttitudeFilterStage
from .core.position_filter import PositionFilterStage


def make_position_filter(estimation: EstimationConfig) -> PositionFilterStage:
    """The position filter; it starts at the epoch of its first measurement."""
    return PositionFilterStage(estimation.position, estimation.vehicle.layout(), estimation.vehicle.mass())


def make_attitude_filter(attitude: AttitudeFilterConfig) -> AttitudeFilterStage:
    """The target-attitude filter; it starts at the epoch of its first measurement."""
    return AttitudeFilterStage(attitude)

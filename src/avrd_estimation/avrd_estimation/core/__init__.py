"""Pure cores of the estimation stage (no ROS): the position filter and the target-attitude filter."""
from .attitude_filter import AttitudeFilterStage
from .position_filter import PositionFilterStage

__all__ = ["AttitudeFilterStage", "PositionFilterStage"]

"""What the camera hands the flight software each cycle: the four flash frames and their context (no truth)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from avrd_common.types import ImuSample, Lens


@dataclass
class Frames:
    """What the camera delivers for one cycle: the frames of the four flashes and their context."""

    cycle: int
    t0: float  # time of the first flash (the flight software commanded the flashes: it knows when)
    lens: Lens
    imu: ImuSample | None
    images: list[np.ndarray] = field(default_factory=list)  # (H, W) uint8, in FLASH_SEQUENCE order
    fault: str = ""  # the cycle could not be imaged at all (bad truth input), and why
    aid: int = 0  # the docking aid the flight software commanded to flash (avrd_common.aids; 0: the docking face's)

"""The result of an image interpretation (ATITUD/P3P + MPROVE, MCR-84-502 §V.D): the Interpretation dataclass."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Interpretation:
    """Result of ATITUD + MPROVE."""

    valid: bool
    reason: str = ""
    chase_position: np.ndarray | None = None  # primary, m
    target_attitude: np.ndarray | None = None  # quaternion x, y, z, w
    residual_px: float = float("nan")  # final RMS image residual
    passes: int = 0
    candidates: int = 0  # physically admissible solutions found

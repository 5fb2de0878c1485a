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
    prior_d2: float = float("nan")  # the chosen solution's squared Mahalanobis distance to a statistical prior


@dataclass(frozen=True)
class PosePrior:
    """What the filters predict for this epoch, to choose among exact solutions (never to correct them).

    ``attitude_cov`` is the covariance of the small rotation vector that carries the predicted attitude onto
    the measured one (body axes of the prediction, rad²), ``position_cov`` that of the chase position (primary,
    m²); both should already include the measurement's own noise R. A prior without covariances is an angular
    prior only (the nearest attitude is taken).
    """

    attitude: np.ndarray | None = None
    attitude_cov: np.ndarray | None = None
    position: np.ndarray | None = None
    position_cov: np.ndarray | None = None

    @property
    def statistical(self) -> bool:
        return (self.attitude is not None and self.attitude_cov is not None) or (
            self.position is not None and self.position_cov is not None)

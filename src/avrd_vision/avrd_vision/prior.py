"""Which attitude estimate may serve as the vision stage's prior (to pick among the 3-lamp pose solutions).

Three lamps admit up to four exact perspective solutions (P3P); MPROVE refines whichever start it is given.
The attitude filter's estimate is the natural tie-breaker, but only once it means something: at start its
quaternion variance is the report's uninformative 10 (PA), so a prior is offered only below ``max_sigma``.
"""
from __future__ import annotations

import numpy as np

from avrd_common.types import AttitudeEstimate

MAX_PRIOR_SIGMA = 0.1
"""Largest quaternion-component σ (≈ 11°) at which the estimate is trusted as a prior."""


def prior_from_estimate(est: AttitudeEstimate | None, max_sigma: float = MAX_PRIOR_SIGMA) -> np.ndarray | None:
    if est is None or not est.valid:
        return None
    q = np.asarray(est.state[:4], dtype=float)
    var = np.diag(np.asarray(est.cov, dtype=float))[:4]
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(var))) or np.sqrt(var.max()) > max_sigma:
        return None
    return q / np.linalg.norm(q)

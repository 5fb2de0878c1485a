"""Image interpretation, compatibility module (MCR-84-502 §V.D; docs/seed-digest.md §4.5): see core.interpretation.

ATITUD, P3P, MPROVE (eq [34]-[38]) and the choice among solutions now live in the sub-package
``avrd_vision.core.interpretation``, one job per module; this module re-exports the same public names
(the functions, the ``Interpretation`` dataclass and the constants) so that ``from .interpret import ...``
keeps working. New code imports from ``avrd_vision.core.interpretation``.
"""
from __future__ import annotations

from .interpretation import (
    AMBIGUITY_MARGIN_DEG,
    AMBIGUITY_SEPARATION_DEG,
    ATITUD_FACING_SLACK,
    COLLINEAR_SIN,
    FACING_SLACK,
    LAMBDA_MIN,
    MAX_COND,
    MAX_DAMPING_TRIES,
    NEAR_REAL,
    SAME_SOLUTION_DEG,
    STALL_RATIO,
    Interpretation,
    atitud,
    facing_cosines,
    image_check,
    interpret,
    jacobian,
    mprove,
    p3p,
    position_for_attitude,
    predict,
    quat_from_dcm,
)

__all__ = [
    "AMBIGUITY_MARGIN_DEG",
    "AMBIGUITY_SEPARATION_DEG",
    "ATITUD_FACING_SLACK",
    "COLLINEAR_SIN",
    "FACING_SLACK",
    "LAMBDA_MIN",
    "MAX_COND",
    "MAX_DAMPING_TRIES",
    "NEAR_REAL",
    "SAME_SOLUTION_DEG",
    "STALL_RATIO",
    "Interpretation",
    "atitud",
    "facing_cosines",
    "image_check",
    "interpret",
    "jacobian",
    "mprove",
    "p3p",
    "position_for_attitude",
    "predict",
    "quat_from_dcm",
]

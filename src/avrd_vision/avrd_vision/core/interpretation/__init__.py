"""Image interpretation (MCR-84-502 §V.D; docs/seed-digest.md §4.5): three lamp images → chase position, attitude.

One job per module:

- ``projection``: eq [35]-[38] projection u = −f r₂/r₁, v = +f r₃/r₁, H, lamp facing, image checks, quat_from_dcm;
- ``atitud``: ATITUD, the closed-form weak-perspective solution (two mirror branches);
- ``p3p``: every perspective solution (Grunert's quartic), the usual starts of MPROVE;
- ``position``: the chase position for a known target attitude (the prior start);
- ``mprove``: MPROVE, the Newton–Raphson refinement of eq [34], damped near critical views;
- ``result``: the ``Interpretation`` dataclass;
- ``choice``: the choice among the refined solutions (prior, ambiguity margin, frontal);
- ``solve``: ``interpret``, starts → MPROVE on each → admissible → choice.

The package attributes ``atitud``,
``p3p`` and ``mprove`` are the functions, not the modules (so is ``import ….interpretation.p3p as m``); import
from a module with ``from avrd_vision.core.interpretation.p3p import NEAR_REAL``.
"""
from __future__ import annotations

from .atitud import atitud
from .choice import AMBIGUITY_MARGIN_DEG, AMBIGUITY_SEPARATION_DEG, choose
from .mprove import LAMBDA_MIN, MAX_COND, MAX_DAMPING_TRIES, STALL_RATIO, mprove
from .p3p import NEAR_REAL, opencv_p3p, p3p
from .position import position_for_attitude
from .projection import COLLINEAR_SIN, facing_cosines, image_check, jacobian, predict, quat_from_dcm
from .result import Interpretation, PosePrior
from .solve import ATITUD_FACING_SLACK, FACING_SLACK, SAME_SOLUTION_DEG, interpret, interpret_closed_form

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
    "PosePrior",
    "atitud",
    "choose",
    "facing_cosines",
    "image_check",
    "interpret",
    "interpret_closed_form",
    "jacobian",
    "mprove",
    "opencv_p3p",
    "p3p",
    "position_for_attitude",
    "predict",
    "quat_from_dcm",
]

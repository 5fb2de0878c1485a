"""The image interpretation of MCR-84-502 §V.D: P3P/ATITUD starts → MPROVE on each → admissible → choice.

Inputs: the three lamp images (u, v) on the focal plane at the measurement epoch, the chase attitude
from the IMU (A_c) and the lens focal length. Output: chase position in the primary frame (CVPOS) and
target attitude (QMEAS). The target centre is the primary origin (docs/seed-digest.md §4.5).

**Starts** (project design): three points give up to four exact perspective solutions, and ATITUD's two
weak-perspective branches do not always lead to all of them (nor to the right one: near a critical view
the true solution can lie in neither branch's Newton basin). So the starts are every solution of the
P3P quartic (Grunert; a near-real complex pair, two solutions merged by the noise, gives its real part)
and of OpenCV's P3P and AP3P solvers (exact where the quartic's roots are ill-conditioned), each polished by
MPROVE; ATITUD's branches and the prior serve only if none gives anything.

**Admissible solutions**: solutions for which a lamp would be behind the camera or not facing it (the aid was
seen) are dropped, and two starts that reach the same solution count once; among the rest one is chosen
(choice.py).
"""
from __future__ import annotations

from typing import cast

import numpy as np

from avrd_common.geometry import Geometry
from avrd_common.quaternion import angle_between_deg, canonical, dcm

from .atitud import atitud
from .choice import AMBIGUITY_MARGIN_DEG, AMBIGUITY_SEPARATION_DEG, choose
from .mprove import mprove
from .p3p import opencv_p3p, p3p
from .position import position_for_attitude
from .projection import facing_cosines, image_check, predict
from .result import Interpretation, PosePrior

FACING_SLACK = 0.05
"""A refined solution may put the aid up to ~3° beyond its visible cone (image noise) and still count."""
ATITUD_FACING_SLACK = 0.35
"""An ATITUD branch whose aid faces away by more than this (in cosine, ~20°) is not refined."""
SAME_SOLUTION_DEG = 0.05
"""Refined solutions closer than this in attitude are one solution (reached from two starts). Near a critical
view distinct exact solutions can be as close as a degree (tested): they are kept apart for the choice."""


def _distinct(starts: list[tuple[np.ndarray, np.ndarray]]) -> list[tuple[np.ndarray, np.ndarray]]:
    """The starts with the copies removed (the three solvers mostly find the same exact solutions)."""
    out: list[tuple[np.ndarray, np.ndarray]] = []
    for pos, q in starts:
        # the position test first: it is cheaper and mostly decides (the two tests are pure, so the order does not
        # change the outcome)
        if not any(np.linalg.norm(pos - p0) < 1e-4 * (1.0 + np.linalg.norm(p0))
                   and angle_between_deg(q, q0) < SAME_SOLUTION_DEG for p0, q0 in out):
            out.append((pos, q))
    return out


def _same_solution(a: Interpretation, b: Interpretation, tol_px: float) -> bool:
    """Two refinements are one solution when their attitudes agree within SAME_SOLUTION_DEG, or when they are
    within AMBIGUITY_SEPARATION_DEG and one has not really converged (a stalled, damped refinement near a critical
    view sits close to the exact solution another start reached: its residual is ten times larger)."""
    d = angle_between_deg(cast(np.ndarray, a.target_attitude), cast(np.ndarray, b.target_attitude))
    if d < SAME_SOLUTION_DEG:
        return True
    exact = 0.1 * tol_px
    return d < AMBIGUITY_SEPARATION_DEG and not (a.residual_px < exact and b.residual_px < exact)


def _chase_attitude(chase_attitude: np.ndarray) -> np.ndarray | None:
    """The IMU's chase attitude as a canonical unit quaternion, or None when it is not one (zero, non-finite)."""
    try:
        q_c = canonical(chase_attitude)
    except ValueError:
        return None
    return q_c if np.all(np.isfinite(q_c)) else None


def interpret(
    uv: np.ndarray,
    chase_attitude: np.ndarray,
    geometry: Geometry,
    focal_m: float,
    pixel_m: float,
    passes: int = 2,
    max_passes: int = 6,
    tol_px: float = 0.05,
    prior_attitude: np.ndarray | None = None,
    ambiguity_margin_deg: float = AMBIGUITY_MARGIN_DEG,
    damped_passes: int = 40,
    prior: PosePrior | None = None,
    refuse_frontal: bool = False,
) -> Interpretation:
    """P3P starts (ATITUD if none), MPROVE on each, then the choice of solution (module docstring). Never raises.

    ``prior``: the filters' prediction with covariances (the joint choice of choice.py); ``prior_attitude``: an
    angular prior only (used when ``prior`` is None or has no covariances).
    """
    q_c = _chase_attitude(chase_attitude)
    if q_c is None:
        return Interpretation(False, "invalid chase attitude")
    uv = np.asarray(uv, dtype=float)
    reason = image_check(uv, geometry, focal_m)
    if reason:
        return Interpretation(False, reason)
    a_c = dcm(q_c)
    cos_lim = np.cos(np.radians(geometry.aid_half_angle_deg))
    # (start, forced Newton passes): a P3P solution gets two polishing passes (Newton converges quadratically
    # from there, so twins reached from two solvers coincide), an approximate start ``passes``
    starts = [(s, min(passes, 2)) for s in _distinct(p3p(uv, q_c, geometry, focal_m)
                                                      + opencv_p3p(uv, q_c, geometry, focal_m))]
    prior_ok = prior_attitude is not None and bool(np.all(np.isfinite(prior_attitude)))
    if not starts:  # numerically degenerate P3P: the weak-perspective branches and the prior
        weak, reason = atitud(uv, q_c, geometry, focal_m)
        if not weak:
            return Interpretation(False, reason)
        starts = [(s, passes) for s in weak]
        # prior_ok implies prior_attitude is not None
        pos_prior = (position_for_attitude(uv, q_c, cast(np.ndarray, prior_attitude), geometry, focal_m)
                     if prior_ok else None)
        if pos_prior is not None:
            assert prior_attitude is not None  # pos_prior is only computed when prior_ok
            starts.append(((pos_prior, canonical(prior_attitude)), passes))
    good: list[Interpretation] = []
    failures: list[str] = []
    for (pos0, q0), n_passes in starts:
        if np.min(facing_cosines(pos0, q0, a_c, geometry)) < cos_lim - ATITUD_FACING_SLACK:
            failures.append("solution has the aid facing away")
            continue  # clearly a solution with the aid turned away: save its refinement
        res = mprove(uv, q_c, pos0, q0, geometry, focal_m, pixel_m, n_passes, max(max_passes, n_passes), tol_px,
                     damped_passes)
        if not res.valid:
            failures.append(res.reason)
            continue
        assert res.chase_position is not None and res.target_attitude is not None  # MPROVE always returns a pose
        if np.min(facing_cosines(res.chase_position, res.target_attitude, a_c, geometry)) < cos_lim - FACING_SLACK:
            failures.append("solution has the aid facing away")
            continue
        same = [i for i, g in enumerate(good) if _same_solution(g, res, tol_px)]
        if same:
            if res.residual_px < good[same[0]].residual_px:
                good[same[0]] = res
            continue  # two starts reached the same solution
        good.append(res)
    if not good:
        return Interpretation(False, failures[0] if failures else "no solution")
    return choose(good, prior_attitude if prior_ok else None, ambiguity_margin_deg, a_c, geometry, prior,
                  refuse_frontal)


def interpret_closed_form(
    uv: np.ndarray,
    chase_attitude: np.ndarray,
    geometry: Geometry,
    focal_m: float,
    pixel_m: float,
    prior_attitude: np.ndarray | None = None,
    ambiguity_margin_deg: float = AMBIGUITY_MARGIN_DEG,
) -> Interpretation:
    """The old (Phase 1/2) system's interpretation: ATITUD's closed-form weak-perspective branches, no P3P and no
    MPROVE ("did not consider perspective", §V.D; MPROVE is a Phase 3 addition, digest §4.5), the branch chosen
    with the angular prior (the last valid measurement: the old system had no attitude filter) or, without one,
    the frontal rule. ``residual_px`` is the branch's own image residual (weak perspective leaves one)."""
    q_c = _chase_attitude(chase_attitude)
    if q_c is None:
        return Interpretation(False, "invalid chase attitude")
    uv = np.asarray(uv, dtype=float)
    weak, reason = atitud(uv, q_c, geometry, focal_m)
    if not weak:
        return Interpretation(False, reason or "no solution")
    a_c = dcm(q_c)
    cos_lim = np.cos(np.radians(geometry.aid_half_angle_deg))
    meas = np.concatenate([uv[:, 0], uv[:, 1]])
    good = []
    for pos, q in weak:
        if np.min(facing_cosines(pos, q, a_c, geometry)) < cos_lim - ATITUD_FACING_SLACK:
            continue
        pred, r = predict(pos, q, a_c, geometry, focal_m)
        if np.any(r[:, 0] <= 0.0) or not np.all(np.isfinite(pred)):
            continue
        residual = float(np.sqrt(np.mean(((meas - pred) / pixel_m) ** 2)))
        good.append(Interpretation(True, "", pos, q, residual, 0))
    if not good:
        return Interpretation(False, "solution has the aid facing away")
    prior_ok = prior_attitude is not None and bool(np.all(np.isfinite(prior_attitude)))
    return choose(good, prior_attitude if prior_ok else None, ambiguity_margin_deg, a_c, geometry, None)


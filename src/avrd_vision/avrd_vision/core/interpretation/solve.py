"""The image interpretation of MCR-84-502 §V.D: P3P/ATITUD starts → MPROVE on each → admissible → choice.

Inputs: the three lamp images (u, v) on the focal plane at the measurement epoch, the chase attitude
from the IMU (A_c) and the lens focal length. Output: chase position in the primary frame (CVPOS) and
target attitude (QMEAS). The target centre is the primary origin (docs/seed-digest.md §4.5).

**Starts** (project design): three points give up to four exact perspective solutions, and ATITUD's two
weak-perspective branches do not always lead to all of them (nor to the right one: near a critical view
the true solution can lie in neither branch's Newton basin). So the starts are every solution of the
P3P quartic (Grunert; a near-real complex pair, two solutions merged by the noise, gives its real part),
each polished by MPROVE; ATITUD's branches and the prior serve only if the quartic gives nothing.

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
from .choice import AMBIGUITY_MARGIN_DEG, choose
from .mprove import mprove
from .p3p import p3p
from .position import position_for_attitude
from .projection import facing_cosines, image_check
from .result import Interpretation

FACING_SLACK = 0.05
"""A refined solution may put the aid up to ~3° beyond its visible cone (image noise) and still count."""
ATITUD_FACING_SLACK = 0.35
"""An ATITUD branch whose aid faces away by more than this (in cosine, ~20°) is not refined."""
SAME_SOLUTION_DEG = 1.0
"""Refined solutions closer than this in attitude are one solution (reached from two starts)."""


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
) -> Interpretation:
    """P3P starts (ATITUD if none), MPROVE on each, then the choice of solution (module docstring). Never raises."""
    try:
        q_c = canonical(chase_attitude)
    except ValueError:
        return Interpretation(False, "invalid chase attitude")
    if not np.all(np.isfinite(q_c)):
        return Interpretation(False, "invalid chase attitude")
    uv = np.asarray(uv, dtype=float)
    reason = image_check(uv, geometry, focal_m)
    if reason:
        return Interpretation(False, reason)
    a_c = dcm(q_c)
    cos_lim = np.cos(np.radians(geometry.aid_half_angle_deg))
    # (start, forced Newton passes): an exact P3P solution gets one polishing pass, an approximate start ``passes``
    starts = [(s, min(passes, 1)) for s in p3p(uv, q_c, geometry, focal_m)]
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
        same = [i for i, g in enumerate(good)
                if angle_between_deg(cast(np.ndarray, g.target_attitude), res.target_attitude) < SAME_SOLUTION_DEG]
        if same:
            if res.residual_px < good[same[0]].residual_px:
                good[same[0]] = res
            continue  # two starts reached the same solution
        good.append(res)
    if not good:
        return Interpretation(False, failures[0] if failures else "no solution")
    return choose(good, prior_attitude if prior_ok else None, ambiguity_margin_deg, a_c, geometry)

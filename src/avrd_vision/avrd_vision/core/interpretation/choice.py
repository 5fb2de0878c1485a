"""Choosing one of the refined MPROVE solutions (MCR-84-502 §V.D; project design): prior, ambiguity, frontal.

**With a statistical prior** (:class:`PosePrior` with covariances: the attitude filter's prediction and the
position filter's, each with the measurement's R added) each solution gets the joint squared Mahalanobis
distance d² = d²_attitude + d²_position to the prediction, and the smallest is taken unless a solution more than
AMBIGUITY_SEPARATION_DEG away is within CHOICE_MARGIN_D2 of it (then: invalid, ambiguous). The position term
is what breaks the loop a prior from the attitude filter alone cannot: a wrong branch is metres off in
position, which the position filter (fed by other measurements and the IMU) knows. A solution far from every
prior (each available term above FAR_D2) is not returned as valid: the measurement is invalid, "far from the
predicted pose"; if the filters have truly drifted, their own lock-out recovery deals with it.

**With an angular prior** (an attitude, no covariance: the last valid measurement, the Table IV-1 harness): the
six residuals cannot pick among exact solutions. Among the admissible ones (solve.py: a lamp behind the camera or
not facing it drops a solution) the one nearest the prior attitude is taken, but only if every other solution
more than AMBIGUITY_SEPARATION_DEG away from it is at least ``ambiguity_margin_deg`` farther from the prior:
otherwise the prior cannot tell them apart and the measurement is invalid ("ambiguous pose"), not a guess.
Without a prior the one whose aid normal points most nearly at the camera is taken (the aid is normally viewed
nearly face-on) (docs/seed-digest.md §4.5) — or, with ``refuse_frontal`` (``vision.frontal_choice: refuse``), the
measurement is invalid when another solution is AMBIGUITY_SEPARATION_DEG or more away: an aid seen obliquely from
afar has two mirror poses equally frontal, and a filter started on the wrong one follows its mirror motion (a
torque-free motion too) after the two cross at face-on; one uniform-phase start crashed so at 3000 deg/h.
"""
from __future__ import annotations

from typing import cast

import numpy as np

from avrd_common.geometry import Geometry
from avrd_common.quaternion import angle_between_deg, canonical, conj, qmul
from avrd_common.stats import chi2_ppf

from .projection import facing_cosines
from .result import Interpretation, PosePrior

AMBIGUITY_MARGIN_DEG = 10.0
"""The solution nearest the prior is taken only if every other one is farther from the prior by this (about
the prior's own error: the Table IV-1 prior is 5° per axis, ~8° in all)..."""
AMBIGUITY_SEPARATION_DEG = 3.0
"""... or within this of the nearest (two near-critical solutions about to merge: either will do)."""
CHOICE_MARGIN_D2 = 6.0
"""A rival within this of the best joint d² (likelihood ratio below e³ ≈ 20: the rival would keep more than 5 %
of the posterior) makes the choice ambiguous."""
FAR_D2 = chi2_ppf(0.9999, 3)
"""Squared distance (3 dof) beyond which a solution is far from a prior (21.1: 1 in 10⁴ for a consistent one)."""


def rotation_vector(q_from: np.ndarray, q_to: np.ndarray) -> np.ndarray:
    """Small rotation (rad, body axes of ``q_from``) that carries ``q_from`` onto ``q_to``: 2·vec(q_from* ⊙ q_to)
    with the scalar part made non-negative, exact as an axis × angle."""
    d = canonical(qmul(conj(q_from), q_to))
    n = float(np.linalg.norm(d[:3]))
    if n < 1e-15:
        return np.zeros(3)
    return d[:3] / n * (2.0 * np.arctan2(n, d[3]))


def prior_distances(g: Interpretation, prior: PosePrior) -> tuple[float | None, float | None]:
    """(d²_attitude, d²_position) of a solution to the prior; None where the prior has no such term."""
    d_att = d_pos = None
    if prior.attitude is not None and prior.attitude_cov is not None:
        e = rotation_vector(prior.attitude, cast(np.ndarray, g.target_attitude))
        d_att = float(e @ np.linalg.solve(prior.attitude_cov, e))
    if prior.position is not None and prior.position_cov is not None:
        e = cast(np.ndarray, g.chase_position) - prior.position
        d_pos = float(e @ np.linalg.solve(prior.position_cov, e))
    return d_att, d_pos


def _choose_statistical(good: list[Interpretation], prior: PosePrior) -> Interpretation:
    parts = [prior_distances(g, prior) for g in good]
    total = [sum(d for d in p if d is not None) for p in parts]
    i_best = int(np.argmin(total))
    best = good[i_best]
    best.candidates = len(good)
    best.prior_d2 = total[i_best]
    rivals = [t for j, (g, t) in enumerate(zip(good, total, strict=True)) if j != i_best
              and t - total[i_best] < CHOICE_MARGIN_D2
              and angle_between_deg(cast(np.ndarray, g.target_attitude),
                                    cast(np.ndarray, best.target_attitude)) >= AMBIGUITY_SEPARATION_DEG]
    if rivals:
        return Interpretation(False, f"ambiguous pose: d² {total[i_best]:.1f} and {min(rivals):.1f} to the prediction",
                              best.chase_position, best.target_attitude, best.residual_px, best.passes, len(good),
                              total[i_best])
    terms = [d for d in parts[i_best] if d is not None]
    if terms and all(d > FAR_D2 for d in terms):
        return Interpretation(False, "far from the predicted pose: d² " + " and ".join(f"{d:.0f}" for d in terms),
                              best.chase_position, best.target_attitude, best.residual_px, best.passes, len(good),
                              total[i_best])
    return best


def choose(
    good: list[Interpretation],
    prior_attitude: np.ndarray | None,
    ambiguity_margin_deg: float,
    a_c: np.ndarray,
    geometry: Geometry,
    prior: PosePrior | None = None,
    refuse_frontal: bool = False,
) -> Interpretation:
    """The solution taken among ``good`` (the distinct admissible solutions, at least one; module docstring).

    A statistical ``prior`` takes precedence; else ``prior_attitude`` (None when there is no usable one: the
    frontal choice). The result's ``candidates`` is set to len(good); an ambiguous or far choice is returned
    invalid, with the nearest solution's pose.
    """
    # every solution in ``good`` is an MPROVE result, which always carries a pose (hence the casts)
    if prior is not None and prior.statistical:
        return _choose_statistical(good, prior)
    if prior_attitude is not None:
        dist = [angle_between_deg(prior_attitude, cast(np.ndarray, g.target_attitude)) for g in good]
        best = good[int(np.argmin(dist))]
        rivals = [d for g, d in zip(good, dist, strict=True) if g is not best and d - min(dist) < ambiguity_margin_deg
                  and angle_between_deg(cast(np.ndarray, g.target_attitude),
                                        cast(np.ndarray, best.target_attitude)) >= AMBIGUITY_SEPARATION_DEG]
        if rivals:
            return Interpretation(
                False, f"ambiguous pose: solutions {min(dist):.1f}° and {min(rivals):.1f}° from the prior attitude",
                best.chase_position, best.target_attitude, best.residual_px, best.passes, len(good),
            )
    else:
        def frontal(g: Interpretation) -> float:
            return float(np.mean(facing_cosines(cast(np.ndarray, g.chase_position), cast(np.ndarray, g.target_attitude),
                                                a_c, geometry)))

        best = max(good, key=frontal)
        if refuse_frontal and any(angle_between_deg(cast(np.ndarray, g.target_attitude),
                                                    cast(np.ndarray, best.target_attitude)) >= AMBIGUITY_SEPARATION_DEG
                                  for g in good if g is not best):
            return Interpretation(False, f"ambiguous pose: {len(good)} solutions and no prior to choose",
                                  best.chase_position, best.target_attitude, best.residual_px, best.passes, len(good))
    best.candidates = len(good)
    return best

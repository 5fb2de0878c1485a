"""Choosing one of the refined MPROVE solutions (MCR-84-502 §V.D; project design): prior, ambiguity, frontal.

The six residuals cannot pick among exact solutions. Among the admissible ones (solve.py: a lamp behind the
camera or not facing it drops a solution) the one nearest the prior attitude (the last valid measurement, or a
filter estimate) is taken, but only if every other solution more than AMBIGUITY_SEPARATION_DEG away from it is
at least ``ambiguity_margin_deg`` farther from the prior: otherwise the prior cannot tell them apart and the
measurement is invalid ("ambiguous pose"), not a guess. Without a prior the one whose aid normal points most
nearly at the camera is taken (the aid is normally viewed nearly face-on) (docs/seed-digest.md §4.5).
"""
from __future__ import annotations

from typing import cast

import numpy as np

from avrd_common.geometry import Geometry
from avrd_common.quaternion import angle_between_deg

from .projection import facing_cosines
from .result import Interpretation

AMBIGUITY_MARGIN_DEG = 10.0
"""The solution nearest the prior is taken only if every other one is farther from the prior by this (about
the prior's own error: the Table IV-1 prior is 5° per axis, ~8° in all)..."""
AMBIGUITY_SEPARATION_DEG = 3.0
"""... or within this of the nearest (two near-critical solutions about to merge: either will do)."""


def choose(
    good: list[Interpretation],
    prior_attitude: np.ndarray | None,
    ambiguity_margin_deg: float,
    a_c: np.ndarray,
    geometry: Geometry,
) -> Interpretation:
    """The solution taken among ``good`` (the distinct admissible solutions, at least one; module docstring).

    ``prior_attitude`` is None when there is no usable prior (none given, or not finite): the frontal choice.
    The result's ``candidates`` is set to len(good); an ambiguous choice is returned invalid, with the
    nearest solution's pose.
    """
    # every solution in ``good`` is an MPROVE result, which always carries a pose (hence the casts)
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
    best.candidates = len(good)
    return best

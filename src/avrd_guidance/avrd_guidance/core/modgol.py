"""MODGOL: keep the path to the goal clear of the target (§VI.B, third margin), plus body-clearance helpers.

Report: "subroutine MODGOL analyzes the path from the current position to the goal. If it finds that the
goal is on the far side of the target and that the path passes too close to the target, it revises the
goal. The new goal it selects is on the shortest circular path around the target at a safe distance."

Choices (the seed has no MODGOL body):

* "Passes too close": the straight segment chase → goal comes within ``safe_radius`` of the target centre
  at an interior point (0 < s < 1 along the segment). A goal that is itself inside the safe sphere but
  approached from its own side (the docking approach) has its closest point at the goal end, so it is
  not revised; a goal on the far side always has an interior closest point.
* The circular path lies in the plane through the target centre, the chase and the goal (for a goal
  exactly opposite, the plane also containing the primary axis least aligned with the chase). The shortest
  path from an outside point is tangent line → arc → tangent line; its nearest goal is the tangent point,
  advanced at least ``step`` along the arc (so a chase already on the circle keeps moving). From inside
  the safe sphere, the new goal is on the circle ``step`` ahead of the chase's own direction (it backs out
  while going round).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from avrd_common import quaternion as qt


@dataclass
class ModGoal:
    """MODGOL result: the (possibly revised) goal and why."""

    goal: np.ndarray
    modified: bool
    closest_approach: float  # m, of the straight path to the target centre (interior points), inf if none


def closest_interior_approach(start: np.ndarray, goal: np.ndarray, center: np.ndarray) -> float:
    """Distance from ``center`` to the segment start→goal at an interior point; inf if the closest is an end."""
    d = goal - start
    dd = float(d @ d)
    if dd <= 0.0:
        return float("inf")
    s = float((center - start) @ d) / dd
    if s <= 0.0 or s >= 1.0:
        return float("inf")
    return qt.norm(start + s * d - center)


def _plane_basis(u: np.ndarray, toward: np.ndarray) -> np.ndarray:
    """Unit w ⟂ u in the plane of u and ``toward``, pointing toward it (deterministic when degenerate)."""
    w = toward - (toward @ u) * u
    if qt.norm(w) < 1e-9 * max(1.0, qt.norm(toward)):
        axis = np.eye(3)[int(np.argmin(np.abs(u)))]
        w = axis - (axis @ u) * u
    return w / qt.norm(w)


def modify_goal(
    start: np.ndarray,
    goal: np.ndarray,
    safe_radius: float,
    step_deg: float = 20.0,
    center: np.ndarray | None = None,
) -> ModGoal:
    """MODGOL: the goal itself if the straight path is clear, else the nearest goal on the circular detour."""
    start = np.asarray(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    o = np.zeros(3) if center is None else np.asarray(center, dtype=float)
    closest = closest_interior_approach(start, goal, o)
    if not closest < safe_radius:
        return ModGoal(goal.copy(), False, closest)
    p = start - o
    rp = qt.norm(p)
    if rp < 1e-9:
        return ModGoal(goal.copy(), False, closest)
    u = p / rp
    w = _plane_basis(u, goal - o)
    g = goal - o
    phi_goal = float(np.arctan2(g @ w, g @ u))  # in [0, π] by construction of w
    alpha = float(np.arccos(min(1.0, safe_radius / rp))) if rp > safe_radius else 0.0
    phi = min(max(alpha, np.radians(step_deg)), phi_goal)
    new = o + safe_radius * (np.cos(phi) * u + np.sin(phi) * w)
    return ModGoal(new, True, closest)


def cylinder_distance(points: np.ndarray, half_length: float, radius: float) -> np.ndarray:
    """Signed distance (m) of points (…, 3), in target axes, to the target cylinder (axis x); < 0 inside."""
    pts = np.asarray(points, dtype=float)
    ax = np.abs(pts[..., 0]) - half_length
    rad = np.hypot(pts[..., 1], pts[..., 2]) - radius
    outside = np.hypot(np.maximum(ax, 0.0), np.maximum(rad, 0.0))
    inside = np.minimum(np.maximum(ax, rad), 0.0)
    return outside + inside

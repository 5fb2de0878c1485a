"""End-of-run detection (DOKCHK, and the crash test the seed lacks) and the docking metrics.

DOKCHK (STATE, DOKRAD, HDT, T → DOCKED) is called once per cycle in the seed and its body is missing
(docs/seed-digest.md §7, §8). Our choices:

* **docked**: the chase fixture tip (HDC, chase axes) and the target fixture tip (HDT, target axes) are
  within ``docking_radius`` (DOKRAD). It takes precedence over a crash.
* **crashed**: the chase body (a box of half sizes ``chase_half_size``, chase axes) intersects the target
  body (a cylinder along target x, ``target_half_length``/``target_radius``, centred on the target's
  centre of mass). The fixtures themselves are not part of either body. The test is exact up to a
  1 mm tolerance: a bounding-sphere reject, then the distance between the two convex sets by an
  accelerated projected-gradient iteration, bracketed by a support-function lower bound (no sampling, no
  sphere approximation).

Metrics reported with every outcome: ``closing_speed_mps`` is the relative velocity of the chase tip
toward the target tip (along the tip-to-tip line; along the target docking axis −x_t when the tips
coincide), positive when closing; ``lateral_miss_m`` is the distance of the chase tip from the target
docking axis (the line through the target centre along x_t); ``misalignment_deg`` is the angle between
chase +x and target −x (what Table IV-2 reports at docking).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from avrd_common import quaternion as qt
from avrd_common import rigid_body as rb
from avrd_common.geometry import Geometry
from avrd_common.outcomes import Outcome

Vec = NDArray[np.float64]

CRASH_TOLERANCE = 1e-3
"""Bodies closer than 1 mm count as touching."""


@dataclass
class DockingMetrics:
    """Fixture-tip geometry between the two bodies at one instant."""

    tip_distance_m: float
    closing_speed_mps: float
    lateral_miss_m: float
    misalignment_deg: float


def docking_metrics(chase_position: ArrayLike, chase_velocity: ArrayLike, chase_attitude: ArrayLike,
                    chase_rate_body: NDArray[np.floating] | Sequence[float], target_attitude: ArrayLike,
                    target_rate_body: NDArray[np.floating] | Sequence[float], geometry: Geometry) -> DockingMetrics:
    """Tip distance, closing speed, lateral miss and misalignment (all primary frame, target at the origin)."""
    a_c, a_t = qt.dcm(chase_attitude), qt.dcm(target_attitude)
    hdc, hdt = np.asarray(geometry.chase_docking_tip, float), np.asarray(geometry.target_docking_tip, float)
    p_c = np.asarray(chase_position, float) + a_c.T @ hdc
    v_c = np.asarray(chase_velocity, float) + a_c.T @ np.cross(chase_rate_body, hdc)
    p_t = a_t.T @ hdt
    v_t = a_t.T @ np.cross(target_rate_body, hdt)
    x_t = a_t[0]  # target +x (docking axis) in primary
    sep = p_t - p_c
    dist = float(np.linalg.norm(sep))
    toward = sep / dist if dist > 1e-6 else -x_t
    closing = float((v_c - v_t) @ toward)
    lateral = float(np.linalg.norm(p_c - (p_c @ x_t) * x_t))
    cosang = float(np.clip(a_c[0] @ (-x_t), -1.0, 1.0))
    return DockingMetrics(dist, closing, lateral, float(np.degrees(np.arccos(cosang))))


def _project_box(p: Vec, centre: Vec, axes: Vec, half: Vec) -> Vec:
    local = axes @ (p - centre)
    return centre + axes.T @ np.clip(local, -half, half)


def _project_cylinder(p: Vec, axes: Vec, half_length: float, radius: float) -> Vec:
    local = axes @ p
    local[0] = min(max(local[0], -half_length), half_length)
    rho = float(np.hypot(local[1], local[2]))
    if rho > radius:
        local[1:] *= radius / rho
    return axes.T @ local


def _separation(chase_position: ArrayLike, chase_attitude: ArrayLike, target_attitude: ArrayLike,
                geometry: Geometry, decide: float | None, iterations: int = 500) -> tuple[float, float]:
    """(upper, lower) bounds of the box–cylinder distance.

    Upper bound: accelerated projected gradient (FISTA) on ½ dist(p, cylinder)² over points p of the box;
    every iterate is a real pair of points, so |p − P_cyl(p)| bounds the distance from above. Lower bound:
    for the current direction n (cylinder → box), min_box n·p − max_cyl n·q from the two support functions
    (box: Σ half_i |n·e_i|; cylinder: L|n·x_t| + R·√(1 − (n·x_t)²)). Stops when the bounds meet within
    1e-7 m, or, with ``decide`` set, as soon as the answer to "distance < decide" is certain. Beyond the
    bounding spheres it returns (inf, sphere gap) without iterating.
    """
    centre = np.asarray(chase_position, dtype=float)
    half = np.asarray(geometry.chase_half_size, dtype=float)
    hl, rad = float(geometry.target_half_length), float(geometry.target_radius)
    gap = math.sqrt(float(centre @ centre)) - math.sqrt(float(half @ half)) - math.hypot(hl, rad)
    if gap > 0.0:  # bounding spheres apart: only a lower bound, no iteration
        return math.inf, gap
    axes_c, axes_t = qt.dcm(chase_attitude), qt.dcm(target_attitude)  # rows: body axes in primary
    x_prev = y = centre.copy()
    tk, best, lower = 1.0, math.inf, 0.0
    for _ in range(iterations):
        x = _project_box(_project_cylinder(y, axes_t, hl, rad), centre, axes_c, half)
        d = x - _project_cylinder(x, axes_t, hl, rad)
        ub = math.sqrt(float(d @ d))
        best = min(best, ub)
        if ub == 0.0:
            return 0.0, 0.0
        n = d / ub
        na = float(axes_t[0] @ n)
        lb = float(n @ centre - half @ np.abs(axes_c @ n)) - hl * abs(na) - rad * math.sqrt(max(0.0, 1.0 - na * na))
        lower = max(lower, lb)
        if best - lower < 1e-7 or (decide is not None and (best < decide or lower >= decide)):
            break
        t_next = 0.5 * (1.0 + math.sqrt(1.0 + 4.0 * tk * tk))
        y = x + ((tk - 1.0) / t_next) * (x - x_prev)
        x_prev, tk = x, t_next
    return best, lower


def body_distance(chase_position: ArrayLike, chase_attitude: ArrayLike, target_attitude: ArrayLike,
                  geometry: Geometry) -> float:
    """Distance (m) between the chase box and the target cylinder (0 when they overlap).

    Inside the bounding spheres it is exact to 1e-7 m (see :func:`_separation`); beyond them it returns the
    gap between the bounding spheres, a positive lower bound.
    """
    ub, lb = _separation(chase_position, chase_attitude, target_attitude, geometry, None)
    return lb if math.isinf(ub) else ub


def is_crashed(chase_position: ArrayLike, chase_attitude: ArrayLike, target_attitude: ArrayLike,
               geometry: Geometry) -> bool:
    """True when the chase box and the target cylinder touch (within CRASH_TOLERANCE)."""
    ub, _ = _separation(chase_position, chase_attitude, target_attitude, geometry, CRASH_TOLERANCE)
    return ub < CRASH_TOLERANCE


def tip_distance(chase_position: ArrayLike, chase_attitude: ArrayLike, target_attitude: ArrayLike,
                 geometry: Geometry) -> float:
    """Distance between the chase fixture tip (HDC) and the target fixture tip (HDT), m."""
    return float(rb.tip_distance(chase_position, chase_attitude, target_attitude, geometry.chase_docking_tip,
                                 geometry.target_docking_tip))


def detect(chase_position: ArrayLike, chase_attitude: ArrayLike, target_attitude: ArrayLike, geometry: Geometry,
           docking_radius: float) -> Outcome | None:
    """DOKCHK plus the crash test: docked (takes precedence), crashed, or None while clear."""
    if tip_distance(chase_position, chase_attitude, target_attitude, geometry) <= docking_radius:
        return Outcome.DOCKED
    if is_crashed(chase_position, chase_attitude, target_attitude, geometry):
        return Outcome.CRASHED
    return None

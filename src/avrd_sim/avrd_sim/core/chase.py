"""6-DOF chase truth: the report's STATE(14) and its derivative (STPRIM, 902, whose body the seed lacks).

State layout (docs/seed-digest.md §3.1): r (0:3) and v (3:6) in the primary frame; L (6:9) angular momentum in the
primary frame; q (9:13) chase attitude relative to primary, scalar last; m (13) mass, kg.

Equations of motion (our STPRIM):

* ṙ = v;  v̇ = A(q)ᵀ F_body / m + n²(3(R̂·r)R̂ − r)  (thrust + gravity gradient, :mod:`.orbit`);
* L̇ = A(q)ᵀ τ_body;  q̇ = ½ q ⊙ [ω; 0],  ω = I(m)⁻¹ A(q) L  (ANGVEC);
* ṁ = −Σ AK·F_j  (AK = FUEL_PER_IMPULSE);
* I(m) = INERCV + FULDIS·(m − MEMPTV) (COMPKn), diagonal.

Choice (time-varying inertia): as in the report's state, L is the integrated quantity and ω is recomputed
from the *current* I(m). This treats the fuel as rigidly attached and ignores jet damping (the İω term
and the momentum carried off by the exhaust); over a 200 kg load the inertia changes by ≈ 10 %, so the
neglected terms are tiny against the thruster torques.

Thrust: force and torque per unit on/off are :class:`~avrd_common.geometry.ThrusterLayout`'s
``force_matrix`` / ``torque_matrix``; each firing scales its thruster by (1 + ε), ε drawn once per
firing by the caller (:mod:`.truth`).
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common import rigid_body as rb
from avrd_common.geometry import ThrusterLayout
from avrd_common.types import ChaseTruth

Vec = NDArray[np.float64]

STATE_SIZE = 14
POS, VEL, MOM, ATT, MASS = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 13), 13


def inertia_diag(mass: float) -> Vec:
    """I(m) = INERCV + FULDIS·(m − MEMPTV), diagonal, kg·m² (COMPKn)."""
    return rb.chase_inertia_diag(mass)


def thrust_effects(layout: ThrusterLayout, magnitude: ArrayLike,
                   matrices: tuple[Vec, Vec] | None = None) -> tuple[Vec, Vec, float]:
    """Body force (N), body torque (N·m) and mass rate (kg/s) of the thrusters at ``magnitude``.

    ``magnitude`` (14,) is the on/off state times (1 + ε) of each firing (0 = off). ṁ = −Σ AK·F_j.
    ``matrices``: ``(layout.force_matrix, layout.torque_matrix)`` as those properties return them, when the caller
    keeps them (they are rebuilt at every access).
    """
    e = np.asarray(magnitude, dtype=float)
    force_matrix, torque_matrix = matrices if matrices is not None else (layout.force_matrix, layout.torque_matrix)
    force = force_matrix @ e
    torque = torque_matrix @ e
    mdot = -c.FUEL_PER_IMPULSE * float(layout.forces @ e)
    return force, torque, mdot


def pack_state(position: ArrayLike, velocity: ArrayLike, angular_momentum: ArrayLike, attitude: ArrayLike,
               mass: float) -> Vec:
    """The STATE(14) vector from its parts."""
    return np.concatenate([np.asarray(position, float), np.asarray(velocity, float),
                           np.asarray(angular_momentum, float), qt.normalize(attitude), [float(mass)]])


def chase_derivative(t: float, y: list[float], force_body: tuple[float, float, float],
                     torque_body: tuple[float, float, float], mdot: float, n: float = c.MEAN_MOTION) -> list[float]:
    """STPRIM (902) on plain floats: d(STATE)/dt for constant body force/torque over the sub-step.

    Written without numpy because it runs 4× per 1/30 s sub-step (a 300 s run is ≈ 36 000 calls).
    """
    rx, ry, rz, vx, vy, vz, lx, ly, lz, x, yq, z, s, m = y
    q = [x, yq, z, s]
    nn = x * x + yq * yq + z * z + s * s
    d = s * s - (x * x + yq * yq + z * z)

    # A(q)ᵀ b = (s² − v·v) b + 2 (v·b) v + 2 s (v × b), normalised by |q|² (inlined for speed)
    bx, by, bz = force_body
    vb = x * bx + yq * by + z * bz
    fx = (d * bx + 2.0 * (vb * x + s * (yq * bz - z * by))) / nn
    fy = (d * by + 2.0 * (vb * yq + s * (z * bx - x * bz))) / nn
    fz = (d * bz + 2.0 * (vb * z + s * (x * by - yq * bx))) / nn
    bx, by, bz = torque_body
    vb = x * bx + yq * by + z * bz
    tx = (d * bx + 2.0 * (vb * x + s * (yq * bz - z * by))) / nn
    ty = (d * by + 2.0 * (vb * yq + s * (z * bx - x * bz))) / nn
    tz = (d * bz + 2.0 * (vb * z + s * (x * by - yq * bx))) / nn
    # gravity gradient (orbit.gravity_gradient, inlined)
    sn, cn = math.sin(n * t), math.cos(n * t)
    proj3 = 3.0 * (rx * sn + rz * cn)
    n2 = n * n
    w = rb.body_rate_floats(q, lx, ly, lz, *rb.chase_inertia_floats(m))
    return [
        vx, vy, vz,
        fx / m + n2 * (proj3 * sn - rx), fy / m - n2 * ry, fz / m + n2 * (proj3 * cn - rz),
        tx, ty, tz,
        *rb.quaternion_rate_floats(q, *w),
        mdot,
    ]


def rate_body(state: ArrayLike) -> Vec:
    """Chase body rate ω = I(m)⁻¹ A(q) L (ANGVEC)."""
    y = np.asarray(state, dtype=float)
    return rb.body_rate_any_norm(y[ATT], y[MOM], inertia_diag(y[MASS]))


def to_truth(t: float, state: ArrayLike) -> ChaseTruth:
    """ChaseTruth (the API-boundary dataclass) from a STATE(14) vector."""
    y = np.asarray(state, dtype=float)
    return ChaseTruth(t=float(t), position=y[POS].copy(), velocity=y[VEL].copy(), attitude=y[ATT].copy(),
                      rate_body=rate_body(y), mass=float(y[MASS]))


def pointing_attitude(position: ArrayLike, aim: ArrayLike = (0.0, 0.0, 0.0)) -> Vec | None:
    """Attitude with body +x from ``position`` toward ``aim`` and body z as close as possible to primary +z.

    Returns None when the two points coincide. When the line of sight is vertical, primary +x stands in for +z.
    """
    los = np.asarray(aim, dtype=float) - np.asarray(position, dtype=float)
    rng = np.linalg.norm(los)
    if not np.isfinite(rng) or rng < 1e-9:
        return None
    bx = los / rng
    up = np.array([0.0, 0.0, 1.0])
    bz = up - (up @ bx) * bx
    if np.linalg.norm(bz) < 1e-9:
        up = np.array([1.0, 0.0, 0.0])
        bz = up - (up @ bx) * bx
    bz /= np.linalg.norm(bz)
    by = np.cross(bz, bx)
    return qt.from_dcm(np.vstack([bx, by, bz]))  # rows = body axes in primary = A(q)

"""RPY: attitude errors that point the chase docking fixture at the target's fixture tip (eq [39]–[42]).

The report's RPY (§VI.A) always uses the filter estimates: it propagates the position estimate and the
target attitude estimate 1.2333 s ahead (Euler, thrusters off), then

* [39] p = A_c (A_tᵀ h_dt − x̂)   (chase CoM → target fixture tip, chase axes)
* [40] yaw error   = tan⁻¹(−p₂ / p₁)
* [41] pitch error = tan⁻¹( p₃ / p₁)
* [42] roll error  = tan⁻¹(−r₃ / r₂),  r = A_c A_tᵀ (0, −1, 0)ᵀ (target −y in chase axes).

Errors are returned in torque-axis order (roll about x, pitch about y, yaw about z). With these signs a
positive error is corrected by a negative torque about the same axis, and d(error)/dt = chase body rate
minus the rate of the goal attitude (checked in the tests).

Choices (seed unclear): ATAN2 is used (the seed's ATAN/ATAN2 is illegible), so a target behind the chase
gives errors near ±180° that still turn the chase the right way. The chase attitude A_c is the IMU's at
the decision time (the report propagates only position and target attitude). Error rates, which the seed
does not define, are a finite difference of the same errors with both bodies moved on by ``dt``.
"""
from __future__ import annotations

import numpy as np

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common import rigid_body as rb

TARGET_MINUS_Y = np.array([0.0, -1.0, 0.0])


def rpy_errors(chase_pos: np.ndarray, a_c: np.ndarray, a_t: np.ndarray, h_dt: np.ndarray) -> np.ndarray:
    """Eq [39]–[42]: (roll, pitch, yaw) errors in rad from the chase position and both DCMs (primary→body)."""
    p = a_c @ (a_t.T @ np.asarray(h_dt, dtype=float) - np.asarray(chase_pos, dtype=float))
    r = a_c @ (a_t.T @ TARGET_MINUS_Y)
    return np.array([np.arctan2(-r[2], r[1]), np.arctan2(p[2], p[0]), np.arctan2(-p[1], p[0])])


def aid_centering_errors(
    chase_pos: np.ndarray, a_c: np.ndarray, a_t: np.ndarray, lamps: np.ndarray, camera_offset: np.ndarray
) -> np.ndarray:
    """Old (Phase 2) RPY: (roll, pitch, yaw) errors in rad that centre the light pattern in the field of view.

    Yaw and pitch are eq [40]–[41] applied to the line of sight from the camera (h_c, chase axes) to the
    centre of the three lamps, p = A_c (A_tᵀ h̄_t − x) − h_c; the image of the lamps' centre is at
    u = f·tan(yaw error), v = f·tan(pitch error), so the errors vanish when the pattern is in the middle of
    the image. Roll aligns the camera with the lights, eq [42] (lamps 1 and 3 lie along target y).
    """
    h_aid = np.asarray(lamps, dtype=float).reshape(-1, 3).mean(axis=0)
    p = a_c @ (a_t.T @ h_aid - np.asarray(chase_pos, dtype=float)) - np.asarray(camera_offset, dtype=float)
    r = a_c @ (a_t.T @ TARGET_MINUS_Y)
    return np.array([np.arctan2(-r[2], r[1]), np.arctan2(p[2], p[0]), np.arctan2(-p[1], p[0])])


def target_body_rate(q_t: np.ndarray, l_primary: np.ndarray, inv_inertia_diag: np.ndarray) -> np.ndarray:
    """Eq [15]: target body rate ω = I⁻¹ A_t(q) L, with L in the primary frame (:func:`rigid_body.body_rate`)."""
    return rb.body_rate(q_t, l_primary, inv_inertia_diag)


def euler_target_attitude(q_t: np.ndarray, w_t_body: np.ndarray, dt: float) -> np.ndarray:
    """One Euler step of q̇ = ½ q ⊙ [ω; 0] (eq [3] without the RK2 correction), renormalised."""
    q_t = np.asarray(q_t, dtype=float)
    dq = 0.5 * qt.qmul(q_t, np.concatenate([np.asarray(w_t_body, dtype=float), [0.0]])) * dt
    return qt.normalize(q_t + dq)


def predicted_rpy_errors(
    pos_state: np.ndarray,
    a_c: np.ndarray,
    q_t: np.ndarray,
    w_t_body: np.ndarray,
    h_dt: np.ndarray,
    dt: float = c.CYCLE_DT,
) -> np.ndarray:
    """RPY: errors at the end of the decision interval, both estimates propagated ``dt`` by Euler, thrusters off."""
    pos_state = np.asarray(pos_state, dtype=float)
    x = pos_state[:3] + pos_state[3:6] * dt
    return rpy_errors(x, a_c, qt.dcm(euler_target_attitude(q_t, w_t_body, dt)), h_dt)


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to (−π, π]."""
    return np.arctan2(np.sin(angle), np.cos(angle))


def rpy_error_rates(
    pos_state: np.ndarray,
    q_c: np.ndarray,
    w_c_body: np.ndarray,
    q_t: np.ndarray,
    w_t_body: np.ndarray,
    h_dt: np.ndarray,
    dt: float = 0.5,
    aid: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """d(error)/dt of :func:`rpy_errors` (rad/s): both bodies and the chase position moved on by ``dt``.

    ``aid`` = (lamps, camera offset): the rates of :func:`aid_centering_errors` instead (old system).
    """
    pos_state = np.asarray(pos_state, dtype=float)

    def err(x: np.ndarray, qc: np.ndarray, qtt: np.ndarray) -> np.ndarray:
        if aid is None:
            return rpy_errors(x, qt.dcm(qc), qt.dcm(qtt), h_dt)
        return aid_centering_errors(x, qt.dcm(qc), qt.dcm(qtt), aid[0], aid[1])

    e0 = err(pos_state[:3], q_c, q_t)
    q_c1 = qt.integrate_body_rate(q_c, w_c_body, dt)
    q_t1 = qt.integrate_body_rate(q_t, w_t_body, dt)
    e1 = err(pos_state[:3] + pos_state[3:6] * dt, q_c1, q_t1)
    return wrap(e1 - e0) / dt

"""Quaternion and direction-cosine conventions used by every AVRD module (written down once).

Conventions (MCR-84-502 §V, checked against eq [9]-[18], [22], [25]; REP-103 axes):

* A quaternion is ``[x, y, z, w]``: **scalar last**, as in the report (q4 is the scalar), in
  ``geometry_msgs/Quaternion`` and in ``scipy.spatial.transform.Rotation.from_quat``.
* ``q`` of a body is its attitude relative to the primary frame. As a scipy ``Rotation`` it is the
  *active* rotation that carries primary axes onto body axes, i.e. ``Rotation.from_quat(q).apply(v_body)``
  gives the same vector in primary coordinates.
* ``dcm(q)`` is the report's ``A(q)`` (DIRMAT, 901): the primary→body direction-cosine matrix,
  ``v_body = A v_primary``, ``A = (q4² − q·q) I + 2 q qᵀ − 2 q4 [q×]``. It equals
  ``Rotation.from_quat(q).as_matrix().T``.
* ``qmul(p, r)`` is the report's ``p ⊙ r`` (QMLT): the Hamilton product, scalar last, ``= T(p) r`` with
  ``T`` from eq [22]. Composition: ``q_b_in_primary = qmul(q_a_in_primary, q_b_in_a)``.
* Kinematics: ``q̇ = ½ q ⊙ [ω_body; 0]`` (eq [3]).
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

Vec = NDArray[np.float64]

IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


def norm(v: ArrayLike) -> float:
    """``np.linalg.norm(v)`` of a float vector (or the Frobenius norm of a matrix), bit for bit, as a float.

    numpy computes it as ``sqrt(x.dot(x))`` on ``x = v.ravel(order="K")``; this does exactly that without the
    argument handling (~3 µs a call, and the hot paths take a few hundred norms a cycle). The dot must stay numpy's:
    OpenBLAS fuses its multiply-adds, so a sum of squares written out in Python differs in the last bit about a
    third of the time.
    """
    x = np.asarray(v, dtype=float).ravel(order="K")
    return math.sqrt(x.dot(x))


def normalize(q: ArrayLike) -> Vec:
    """Unit quaternion, sign kept (a filter's covariance is tied to the sign it carries)."""
    q = np.asarray(q, dtype=float)
    n = norm(q)
    if not np.isfinite(n) or n == 0.0:
        raise ValueError(f"cannot normalise quaternion {q!r}")
    return q / n


def normalize_floats(q: list[float] | tuple[float, ...]) -> list[float]:
    """:func:`normalize` of four floats, as floats: the norm is numpy's (:func:`norm`), each division the array's."""
    n = norm(np.array(q, dtype=float))
    if not math.isfinite(n) or n == 0.0:
        raise ValueError(f"cannot normalise quaternion {q!r}")
    return [v / n for v in q]


def canonical(q: ArrayLike) -> Vec:
    """Unit quaternion with non-negative scalar part (q and −q are the same attitude)."""
    q = normalize(q)
    return -q if q[3] < 0.0 else q


def skew(v: ArrayLike) -> Vec:
    """[v×], so that skew(a) @ b == cross(a, b) (the report's [h×] of eq [36])."""
    x, y, z = np.asarray(v, dtype=float).tolist()
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def cross(a: ArrayLike, b: ArrayLike) -> Vec:
    """``np.cross`` of two 3-vectors, bit for bit: numpy forms each component as two products and a difference
    (``a₁b₂ − a₂b₁``, …), elementwise, which floats reproduce exactly, without its ~8 µs of axis handling."""
    a0, a1, a2 = np.asarray(a, dtype=float).reshape(3).tolist()
    b0, b1, b2 = np.asarray(b, dtype=float).reshape(3).tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def tmat(q: ArrayLike) -> Vec:
    """T(q) of eq [22]: left-multiplication matrix, ``qmul(q, r) == tmat(q) @ r``."""
    q1, q2, q3, q4 = np.asarray(q, dtype=float).tolist()
    return np.array(
        [
            [q4, -q3, q2, q1],
            [q3, q4, -q1, q2],
            [-q2, q1, q4, q3],
            [-q1, -q2, -q3, q4],
        ]
    )


def qmul(p: ArrayLike, r: ArrayLike) -> Vec:
    """Hamilton product ``p ⊙ r``, scalar last (QMLT). Written out in scalars: it is on every hot path."""
    return np.array(qmul_floats(np.asarray(p, dtype=float).reshape(4).tolist(),
                                np.asarray(r, dtype=float).reshape(4).tolist()))


def qmul_floats(p: list[float] | tuple[float, ...],
                r: list[float] | tuple[float, ...]) -> tuple[float, float, float, float]:
    """:func:`qmul` on four plain floats each (the same expressions: callers that stay in floats skip two arrays)."""
    p1, p2, p3, p4 = p
    r1, r2, r3, r4 = r
    return (
        p4 * r1 + r4 * p1 + p2 * r3 - p3 * r2,
        p4 * r2 + r4 * p2 + p3 * r1 - p1 * r3,
        p4 * r3 + r4 * p3 + p1 * r2 - p2 * r1,
        p4 * r4 - p1 * r1 - p2 * r2 - p3 * r3,
    )


def conj(q: ArrayLike) -> Vec:
    """Conjugate (inverse of a unit quaternion)."""
    q = np.asarray(q, dtype=float)
    return np.array([-q[0], -q[1], -q[2], q[3]])


def dcm(q: ArrayLike) -> Vec:
    """A(q): primary→body direction-cosine matrix (DIRMAT, 901). Accepts a non-unit q as is.

    ``A = (q4² − q·q) I + 2 q qᵀ − 2 q4 [q×]``, expanded element by element (it is called ~10⁴ times a run).
    """
    return dcm_of(*np.asarray(q, dtype=float).reshape(4).tolist())


def dcm_of(x: float, y: float, z: float, w: float) -> Vec:
    """:func:`dcm` of the quaternion (x, y, z, w) given as four floats (callers that hold floats skip the array)."""
    d = w * w - x * x - y * y - z * z
    return np.array(
        [
            [d + 2 * x * x, 2 * (x * y + w * z), 2 * (x * z - w * y)],
            [2 * (x * y - w * z), d + 2 * y * y, 2 * (y * z + w * x)],
            [2 * (x * z + w * y), 2 * (y * z - w * x), d + 2 * z * z],
        ]
    )


def from_dcm(a: ArrayLike) -> Vec:
    """Inverse of :func:`dcm` (via scipy, which handles every branch robustly)."""
    from scipy.spatial.transform import Rotation

    return canonical(Rotation.from_matrix(np.asarray(a, dtype=float).T).as_quat())


def rotate_to_primary(q: ArrayLike, v_body: ArrayLike) -> Vec:
    """Body-frame vector → primary frame (``A(q)ᵀ v``)."""
    return dcm(q).T @ np.asarray(v_body, dtype=float)


def rotate_to_body(q: ArrayLike, v_primary: ArrayLike) -> Vec:
    """Primary-frame vector → body frame (``A(q) v``)."""
    return dcm(q) @ np.asarray(v_primary, dtype=float)


def from_ypr_deg(yaw: float, pitch: float, roll: float) -> Vec:
    """Attitude from a yaw–pitch–roll (3-2-1, z-y'-x'') sequence in degrees (INIPAR's PHI, PSI, THETA).

    The body is first yawed about primary z, then pitched about the new y, then rolled about the new x.
    """
    from scipy.spatial.transform import Rotation

    return canonical(Rotation.from_euler("ZYX", [yaw, pitch, roll], degrees=True).as_quat())


def angle_between_deg(p: ArrayLike, q: ArrayLike) -> float:
    """Rotation angle (deg) of ``p* ⊙ q``: the attitude error between two quaternions."""
    d = qmul(conj(normalize(p)), normalize(q))
    return float(np.degrees(2.0 * np.arctan2(np.linalg.norm(d[:3]), abs(d[3]))))


def integrate_body_rate(q: ArrayLike, omega_body: ArrayLike, dt: float) -> Vec:
    """Exact attitude update for a constant body rate over dt: ``q ⊙ exp(½ ω dt)``."""
    return np.array(integrate_body_rate_floats(q, omega_body, dt))


def integrate_body_rate_floats(q: ArrayLike, omega_body: ArrayLike, dt: float) -> tuple[float, float, float, float]:
    """:func:`integrate_body_rate` as four floats: the same arithmetic in the same order, on floats where it is
    elementwise (|ω| stays numpy's, :func:`norm`; ``math.sin``/``math.cos`` are the same libm calls numpy makes
    for a scalar float64), so the same bits without the temporary arrays (the FDI, the position filter's
    attitude track and RPY call it several times a cycle)."""
    w = np.asarray(omega_body, dtype=float)
    n = norm(w)
    angle = n * dt
    pq = np.asarray(q, dtype=float).reshape(4).tolist()
    if abs(angle) < 1e-15:
        return qmul_floats(pq, (0.0, 0.0, 0.0, 1.0))
    if not math.isfinite(angle):  # numpy's sin(±inf) is nan (math.sin raises): keep the array form
        axis = w / n
        dq = np.concatenate([axis * np.sin(angle / 2.0), [np.cos(angle / 2.0)]])
        return qmul_floats(pq, dq.tolist())
    wx, wy, wz = w.reshape(3).tolist()
    s = math.sin(angle / 2.0)
    return qmul_floats(pq, (wx / n * s, wy / n * s, wz / n * s, math.cos(angle / 2.0)))

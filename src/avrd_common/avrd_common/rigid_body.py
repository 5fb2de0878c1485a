"""Rigid-body helpers every stage shares: body rate from angular momentum (ANGVEC), the RK2 attitude step of
eq [3]-[6], torque-free RK4 propagation, the chase inertia (INERCV + FULDIS) and the docking-fixture tips.

One home for each (they were written three times). Conventions as in :mod:`avrd_common.quaternion`:
scalar-last quaternions, ``dcm(q)`` the primary→body A(q), L in the primary frame, ω in body axes.
"""
from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import constants as c
from . import quaternion as qt

Vec = NDArray[np.float64]
Rk2Form = Literal["heun", "as_printed"]

_I0 = np.array(c.EMPTY_INERTIA_DIAG, dtype=float)
_IF = np.array(c.FUEL_INERTIA_PER_KG_DIAG, dtype=float)


# --- inertia ------------------------------------------------------------------------------------------
def chase_inertia_diag(mass: float) -> Vec:
    """Chase principal inertia, kg·m²: INERCV + FULDIS·(m − MEMPTV) (INIPAR, COMPKn; fuel never below 0)."""
    fuel = max(float(mass) - c.EMPTY_MASS, 0.0)
    return _I0 + _IF * fuel


def chase_inertia_floats(mass: float) -> tuple[float, float, float]:
    """:func:`chase_inertia_diag` on plain floats, for the truth's derivative (called ~10⁵ times a run).

    Not clipped: the truth's mass never falls below MEMPTV (the run ends at fuel exhaustion), except by rounding
    inside the last RK4 stage, where the unclipped formula is the smooth one.
    """
    df = mass - c.EMPTY_MASS
    return (c.EMPTY_INERTIA_DIAG[0] + c.FUEL_INERTIA_PER_KG_DIAG[0] * df,
            c.EMPTY_INERTIA_DIAG[1] + c.FUEL_INERTIA_PER_KG_DIAG[1] * df,
            c.EMPTY_INERTIA_DIAG[2] + c.FUEL_INERTIA_PER_KG_DIAG[2] * df)


# --- body rate (ANGVEC, eq [8], [15]) ---------------------------------------------------------------
def body_rate(q: ArrayLike, angular_momentum: ArrayLike, inv_inertia_diag: ArrayLike) -> Vec:
    """ω = I⁻¹ A(q) L for a unit quaternion (eq [15]; the filters' and guidance's model of the target)."""
    return np.asarray(inv_inertia_diag, dtype=float) * (qt.dcm(q) @ np.asarray(angular_momentum, dtype=float))


def body_rate_any_norm(q: ArrayLike, angular_momentum: ArrayLike, inertia_diag: ArrayLike) -> Vec:
    """ω = A(q) L / |q|² / I: as :func:`body_rate`, but exact for a non-unit q (the truth's RK4 stages)."""
    q = np.asarray(q, dtype=float)
    return (qt.dcm(q) @ np.asarray(angular_momentum, dtype=float)) / (q @ q) / np.asarray(inertia_diag, dtype=float)


def body_rate_floats(q: list[float], lx: float, ly: float, lz: float, ix: float, iy: float,
                     iz: float) -> tuple[float, float, float]:
    """:func:`body_rate_any_norm` on plain floats (the truth's hot path: no numpy per-call overhead)."""
    x, y, z, s = q
    # A(q) v = (s² − v·v) L + 2 (v·L) v − 2 s (v × L)
    nn = x * x + y * y + z * z + s * s
    d = s * s - (x * x + y * y + z * z)
    vl = x * lx + y * ly + z * lz
    cx, cy, cz = y * lz - z * ly, z * lx - x * lz, x * ly - y * lx
    return (
        (d * lx + 2.0 * vl * x - 2.0 * s * cx) / (nn * ix),
        (d * ly + 2.0 * vl * y - 2.0 * s * cy) / (nn * iy),
        (d * lz + 2.0 * vl * z - 2.0 * s * cz) / (nn * iz),
    )


def quaternion_rate_floats(q: list[float], w1: float, w2: float, w3: float) -> list[float]:
    """q̇ = ½ q ⊙ [ω; 0] on plain floats (eq [3])."""
    x, y, z, s = q
    return [
        0.5 * (s * w1 + y * w3 - z * w2),
        0.5 * (s * w2 + z * w1 - x * w3),
        0.5 * (s * w3 + x * w2 - y * w1),
        -0.5 * (x * w1 + y * w2 + z * w3),
    ]


# --- attitude propagation ---------------------------------------------------------------------------
def rk2_attitude_step(q: ArrayLike, angular_momentum: ArrayLike, inv_inertia_diag: ArrayLike, dt: float,
                      form: Rk2Form = "heun") -> Vec:
    """One RK2 step of the torque-free attitude, eq [3]-[6] (PRPESA, SETGOL's prediction), renormalised.

    k₁ = (q ⊙ [½ω(q); 0]) Δt, q_t = (q + k₁)/|·|, k₂ = q' ⊙ [½ω(q_t)Δt; 0], q ← (q + ½(k₁+k₂))/|·|, with
    q' = q_t (``"heun"``, a true second-order step) or q' = q (``"as_printed"``: eq [5] as the OCR prints it).
    """
    q = np.asarray(q, dtype=float)
    fast = _rk2_operands(q, angular_momentum, inv_inertia_diag)
    if fast is not None:
        lv, inv = fast
        return np.array(_rk2_step_floats(q.tolist(), lv, inv, dt, form == "heun"))
    # the array form (what _rk2_step_floats computes on floats), for shapes numpy would broadcast
    k1 = qt.qmul(q, np.append(0.5 * body_rate(q, angular_momentum, inv_inertia_diag), 0.0)) * dt  # [3]
    q_t = qt.normalize(q + k1)  # [4]
    front = q_t if form == "heun" else q
    k2 = qt.qmul(front, np.append(0.5 * body_rate(q_t, angular_momentum, inv_inertia_diag) * dt, 0.0))  # [5]
    return qt.normalize(q + 0.5 * (k1 + k2))  # [6]


def _rk2_operands(q: Vec, angular_momentum: ArrayLike,
                  inv_inertia_diag: ArrayLike) -> tuple[Vec, tuple[float, float, float]] | None:
    """(L as a float array, I⁻¹ as three floats) when :func:`_rk2_step_floats` applies (q (4,), L (3,), I⁻¹ (3,) or a
    scalar), else None."""
    lv = np.asarray(angular_momentum, dtype=float)
    inv_arr = np.asarray(inv_inertia_diag, dtype=float)
    if q.shape != (4,) or lv.shape != (3,) or inv_arr.shape not in ((), (3,)):
        return None
    i1, i2, i3 = inv_arr.tolist() if inv_arr.shape else (float(inv_arr),) * 3
    return lv, (i1, i2, i3)


def _rk2_step_floats(q: list[float], lv: Vec, inv: tuple[float, float, float], dt: float,
                     heun: bool) -> list[float]:
    """:func:`rk2_attitude_step` with the elementwise arithmetic on floats: the same operations in the same order
    as the array form (so the same bits), without its dozen temporary arrays (SETGOL predicts up to 20 s ahead in
    ten steps every cycle). ω = I⁻¹ (A(q) L) keeps numpy's matrix product, whose multiply-adds BLAS fuses."""
    i1, i2, i3 = inv
    w1, w2, w3 = (qt.dcm_of(*q) @ lv).tolist()
    k1 = [v * dt for v in qt.qmul_floats(q, (0.5 * (i1 * w1), 0.5 * (i2 * w2), 0.5 * (i3 * w3), 0.0))]  # [3]
    q_t = qt.normalize_floats([a + b for a, b in zip(q, k1, strict=True)])  # [4]
    w1, w2, w3 = (qt.dcm_of(*q_t) @ lv).tolist()
    k2 = qt.qmul_floats(q_t if heun else q,
                        (0.5 * (i1 * w1) * dt, 0.5 * (i2 * w2) * dt, 0.5 * (i3 * w3) * dt, 0.0))  # [5]
    return qt.normalize_floats([a + 0.5 * (b + c) for a, b, c in zip(q, k1, k2, strict=True)])  # [6]


def predict_attitude(q: ArrayLike, angular_momentum: ArrayLike, inv_inertia_diag: ArrayLike, horizon: float,
                     max_step: float = 2.0) -> Vec:
    """The torque-free attitude ``horizon`` s ahead by Heun RK2 in equal sub-steps of at most ``max_step`` s."""
    q = qt.normalize(q)
    if horizon <= 0.0:
        return q
    n = max(1, math.ceil(horizon / max_step))
    h = horizon / n
    fast = _rk2_operands(q, angular_momentum, inv_inertia_diag)
    if fast is not None:  # the steps on floats (rk2_attitude_step's fast path, without the array between steps)
        lv, inv = fast
        ql = q.tolist()
        for _ in range(n):
            ql = _rk2_step_floats(ql, lv, inv, h, True)
        return np.array(ql)
    for _ in range(n):
        q = rk2_attitude_step(q, angular_momentum, inv_inertia_diag, h)
    return q


def propagate_torque_free_rk4(q: ArrayLike, angular_momentum: ArrayLike, inertia_diag: ArrayLike, dt: float,
                              step: float = c.FLASH_DT) -> Vec:
    """The torque-free attitude after ``dt`` by classical RK4 in steps of at most ``step``, renormalised each step.

    The truth integrator's scheme (PROPTR) on numpy arrays, for references and analyses (exact enough to
    judge the filters' RK2 against).
    """
    if not (math.isfinite(dt) and dt >= 0.0 and math.isfinite(step) and step > 0.0):
        raise ValueError(f"propagate_torque_free_rk4: need dt >= 0 and step > 0, got {dt!r}, {step!r}")
    inertia = tuple(float(v) for v in np.asarray(inertia_diag, dtype=float))
    lx, ly, lz = (float(v) for v in np.asarray(angular_momentum, dtype=float))

    def f(y: Vec) -> Vec:
        return np.array(quaternion_rate_floats(y.tolist(), *body_rate_floats(y.tolist(), lx, ly, lz, *inertia)))

    y = np.asarray(q, dtype=float).copy()
    t = 0.0
    while dt - t > 1e-12:
        h = min(step, dt - t)
        k1 = f(y)
        k2 = f(y + 0.5 * h * k1)
        k3 = f(y + 0.5 * h * k2)
        k4 = f(y + h * k3)
        y = y + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        y /= np.linalg.norm(y)
        t += h
    return y


# --- docking fixtures ---------------------------------------------------------------------------------
def rotate_to_primary_many(q: ArrayLike, v_body: ArrayLike) -> Vec:
    """A(q)ᵀ v for one or many quaternions (…, 4) and one body vector (3,): body → primary."""
    qa = np.asarray(q, dtype=float)
    x, y, z, w = qa[..., 0], qa[..., 1], qa[..., 2], qa[..., 3]
    vx, vy, vz = (float(a) for a in np.asarray(v_body, dtype=float))
    d = w * w - x * x - y * y - z * z
    dot = x * vx + y * vy + z * vz
    # A(q)ᵀ v = (w² − q·q) v + 2 (q·v) q + 2 w (q × v)
    return np.stack([d * vx + 2.0 * (dot * x + w * (y * vz - z * vy)),
                     d * vy + 2.0 * (dot * y + w * (z * vx - x * vz)),
                     d * vz + 2.0 * (dot * z + w * (x * vy - y * vx))], axis=-1)


def tip_distance(chase_position: ArrayLike, chase_attitude: ArrayLike, target_attitude: ArrayLike,
                 chase_tip_body: ArrayLike, target_tip_body: ArrayLike) -> Any:
    """|chase fixture tip − target fixture tip| (HDC, HDT; target at the origin), m: what DOKCHK compares with
    DOKRAD and RunStatus.range reports. One instant (a float) or (N, ·) rows (an (N,) array)."""
    p = np.asarray(chase_position, dtype=float)
    if p.ndim == 1:
        p_c = p + qt.rotate_to_primary(chase_attitude, chase_tip_body)
        return float(np.linalg.norm(p_c - qt.rotate_to_primary(target_attitude, target_tip_body)))
    tips = p + rotate_to_primary_many(chase_attitude, chase_tip_body) - rotate_to_primary_many(target_attitude,
                                                                                               target_tip_body)
    return np.linalg.norm(tips, axis=-1)

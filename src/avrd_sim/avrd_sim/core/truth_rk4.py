"""The truth model's RK4 sub-step (PROPTR, 420) in one function: chase STPRIM (902) and target ANGVEC (904) fused.

:class:`~avrd_sim.core.truth.TruthModel` advances its flat state (chase STATE(14) then the target quaternion) by
classical RK4 sub-steps: ``rk4_step_floats`` (:mod:`.rk4`) with the derivative ``chase_derivative`` (:mod:`.chase`)
followed by ``target_derivative`` (:mod:`.target`). This module is the same arithmetic with the function calls, the
list concatenations and the repeated sub-expressions taken out (the truth spends most of its time there: ≈ 37
sub-steps a cycle, four derivatives each):

* |q|² and q₄² − v·v of the chase quaternion are formed once per derivative for the thrust rotation and for the body
  rate (they were formed twice, by the same expression);
* sin(n t) and cos(n t) of the gravity gradient once per distinct time: stages 2 and 3 share t + h/2, and a sub-step's
  last stage is usually the next sub-step's first;
* the chase inertia I(m), the body rates and q̇ inlined, and what is constant over the sub-step (thrust, ṁ, the
  target's momentum and inertia) passed as one flat tuple.

Every element is the same expression, evaluated in the same order, as in the reference functions, so the result
is the same to the last bit (test_truth_rk4 checks it against ``rk4_step_floats`` on random states and thrusts).
"""
from __future__ import annotations

import math

from avrd_common import constants as c

Vec3 = tuple[float, float, float]
Params = tuple[float, ...]
"""What the derivative holds constant over a sub-step, flat (:func:`truth_params`): body force (3), body torque (3),
ṁ, the target's angular momentum (3, primary) and principal inertia (3)."""
Trig = tuple[float, float, float]
"""(t, sin(n t), cos(n t))."""

_N = c.MEAN_MOTION
_N2 = _N * _N
_M0 = c.EMPTY_MASS
_I0X, _I0Y, _I0Z = c.EMPTY_INERTIA_DIAG
_IFX, _IFY, _IFZ = c.FUEL_INERTIA_PER_KG_DIAG


def truth_params(force_body: Vec3, torque_body: Vec3, mdot: float, target_momentum: Vec3,
                 target_inertia: Vec3) -> Params:
    """The flat parameter tuple of :func:`truth_derivative` and :func:`truth_rk4_step`."""
    return (*force_body, *torque_body, mdot, *target_momentum, *target_inertia)


def truth_derivative(y: list[float], sn: float, cn: float, p: Params) -> list[float]:
    """d(state)/dt of the 18-number truth state, with sn, cn = sin(n t), cos(n t) (n = MEAN_MOTION) and ``p`` from
    :func:`truth_params`: ``chase_derivative(t, y[:14], …) + target_derivative(y[14:], …)`` bit for bit."""
    rx, ry, rz, vx, vy, vz, lx, ly, lz, x, yq, z, s, m, qa, qb, qc, qs = y
    fbx, fby, fbz, tbx, tby, tbz, mdot, tlx, tly, tlz, tix, tiy, tiz = p
    # chase: A(q)ᵀ b = (s² − v·v) b + 2 (v·b) v + 2 s (v × b), normalised by |q|²
    v2 = x * x + yq * yq + z * z
    ss = s * s
    nn = v2 + ss
    d = ss - v2
    vb = x * fbx + yq * fby + z * fbz
    fx = (d * fbx + 2.0 * (vb * x + s * (yq * fbz - z * fby))) / nn
    fy = (d * fby + 2.0 * (vb * yq + s * (z * fbx - x * fbz))) / nn
    fz = (d * fbz + 2.0 * (vb * z + s * (x * fby - yq * fbx))) / nn
    vb = x * tbx + yq * tby + z * tbz
    tx = (d * tbx + 2.0 * (vb * x + s * (yq * tbz - z * tby))) / nn
    ty = (d * tby + 2.0 * (vb * yq + s * (z * tbx - x * tbz))) / nn
    tz = (d * tbz + 2.0 * (vb * z + s * (x * tby - yq * tbx))) / nn
    # gravity gradient n²(3(R̂·r)R̂ − r), R̂ = (sin n t, 0, cos n t)
    proj3 = 3.0 * (rx * sn + rz * cn)
    # ω = I(m)⁻¹ A(q) L / |q|²  (rigid_body.body_rate_floats with chase_inertia_floats)
    df = m - _M0
    vl = x * lx + yq * ly + z * lz
    w1 = (d * lx + 2.0 * vl * x - 2.0 * s * (yq * lz - z * ly)) / (nn * (_I0X + _IFX * df))
    w2 = (d * ly + 2.0 * vl * yq - 2.0 * s * (z * lx - x * lz)) / (nn * (_I0Y + _IFY * df))
    w3 = (d * lz + 2.0 * vl * z - 2.0 * s * (x * ly - yq * lx)) / (nn * (_I0Z + _IFZ * df))
    # target: ω = I⁻¹ A(q) L / |q|², L constant
    v2 = qa * qa + qb * qb + qc * qc
    ss = qs * qs
    tnn = v2 + ss
    td = ss - v2
    vl = qa * tlx + qb * tly + qc * tlz
    u1 = (td * tlx + 2.0 * vl * qa - 2.0 * qs * (qb * tlz - qc * tly)) / (tnn * tix)
    u2 = (td * tly + 2.0 * vl * qb - 2.0 * qs * (qc * tlx - qa * tlz)) / (tnn * tiy)
    u3 = (td * tlz + 2.0 * vl * qc - 2.0 * qs * (qa * tly - qb * tlx)) / (tnn * tiz)
    return [
        vx, vy, vz,
        fx / m + _N2 * (proj3 * sn - rx), fy / m - _N2 * ry, fz / m + _N2 * (proj3 * cn - rz),
        tx, ty, tz,
        # q̇ = ½ q ⊙ [ω; 0] (rigid_body.quaternion_rate_floats)
        0.5 * (s * w1 + yq * w3 - z * w2),
        0.5 * (s * w2 + z * w1 - x * w3),
        0.5 * (s * w3 + x * w2 - yq * w1),
        -0.5 * (x * w1 + yq * w2 + z * w3),
        mdot,
        0.5 * (qs * u1 + qb * u3 - qc * u2),
        0.5 * (qs * u2 + qc * u1 - qa * u3),
        0.5 * (qs * u3 + qa * u2 - qb * u1),
        -0.5 * (qa * u1 + qb * u2 + qc * u3),
    ]


def trig_at(t: float) -> Trig:
    """(t, sin(n t), cos(n t)), as chase_derivative computes them (n = MEAN_MOTION)."""
    return t, math.sin(_N * t), math.cos(_N * t)


def truth_rk4_step(t: float, y: list[float], h: float, p: Params,
                   start: Trig | None = None) -> tuple[list[float], Trig]:
    """One classical RK4 sub-step of size ``h`` from ``(t, y)``: ``rk4_step_floats(deriv, t, y, h)`` with
    ``deriv = chase_derivative(…) + target_derivative(…)``, bit for bit (``p``: :func:`truth_params`).

    ``start``: :func:`trig_at` of an earlier evaluation, used when its time is ``t`` (the previous sub-step's end).
    Returns the new state and the trigonometry at ``t + h`` (for the next sub-step)."""
    hh = 0.5 * h
    _, s0, c0 = start if start is not None and start[0] == t else trig_at(t)
    _, s1, c1 = trig_at(t + hh)
    end = trig_at(t + h)
    _, s2, c2 = end
    k1 = truth_derivative(y, s0, c0, p)
    k2 = truth_derivative([a + hh * b for a, b in zip(y, k1, strict=False)], s1, c1, p)
    k3 = truth_derivative([a + hh * b for a, b in zip(y, k2, strict=False)], s1, c1, p)
    k4 = truth_derivative([a + h * b for a, b in zip(y, k3, strict=False)], s2, c2, p)
    h6 = h / 6.0
    out = [a + h6 * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4, strict=False)]
    return out, end

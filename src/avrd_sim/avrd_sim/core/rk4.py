"""Generic fixed-step fourth-order Runge–Kutta (PROPTR / COMPK1–COMPK4, 420–424).

PROPTR advances the truth state over DT in sub-steps ``STEP = AMIN1(<max step>, TLEFT)`` with the
classical RK4 weights (K₁ + 2K₂ + 2K₃ + K₄)/6 (docs/seed-digest.md §4.8; the OCR weights are garbled but the header
says RK4). This module is that scheme for any ``y' = f(t, y)`` on numpy arrays (:func:`rk4_step`) and on lists of
floats (:func:`rk4_step_floats`); the truth model steps with the latter's arithmetic fused with its derivative
(:mod:`.truth_rk4`) and re-normalises its quaternions itself (PROPTR does the same).
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

Deriv = Callable[[float, NDArray[np.float64]], NDArray[np.float64]]


def rk4_step(f: Deriv, t: float, y: NDArray[np.float64], h: float) -> NDArray[np.float64]:
    """One classical RK4 step of size ``h`` from ``(t, y)`` (COMPK1..4 then the weighted sum)."""
    k1 = f(t, y)
    k2 = f(t + 0.5 * h, y + (0.5 * h) * k1)
    k3 = f(t + 0.5 * h, y + (0.5 * h) * k2)
    k4 = f(t + h, y + h * k3)
    return y + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)


def rk4_integrate(f: Deriv, t0: float, y0: NDArray[np.float64], t1: float, step: float) -> NDArray[np.float64]:
    """Integrate from ``t0`` to ``t1`` in steps of ``step``, the last one shortened to land on ``t1``.

    Raises ValueError for a non-positive or non-finite step or ``t1 < t0``.
    """
    if not (np.isfinite(step) and step > 0.0):
        raise ValueError(f"rk4_integrate: step must be positive and finite, got {step!r}")
    if not (np.isfinite(t0) and np.isfinite(t1)) or t1 < t0:
        raise ValueError(f"rk4_integrate: need finite t0 <= t1, got {t0!r}, {t1!r}")
    y = np.asarray(y0, dtype=float).copy()
    n = int(np.ceil((t1 - t0) / step - 1e-9))
    t = t0
    for i in range(n):
        t_next = t1 if i == n - 1 else t0 + (i + 1) * step
        y = rk4_step(f, t, y, t_next - t)
        t = t_next
    return y


FloatDeriv = Callable[[float, list[float]], list[float]]


def rk4_step_floats(f: FloatDeriv, t: float, y: list[float], h: float) -> list[float]:
    """:func:`rk4_step` on a plain list of floats: same scheme, no numpy per-call overhead.

    The truth model's state is 18 numbers; at that size list arithmetic is several times faster than
    numpy's small-array dispatch, and a 300 s run is ≈ 9000 steps.
    """
    hh = 0.5 * h
    k1 = f(t, y)
    k2 = f(t + hh, [a + hh * b for a, b in zip(y, k1, strict=True)])
    k3 = f(t + hh, [a + hh * b for a, b in zip(y, k2, strict=True)])
    k4 = f(t + h, [a + h * b for a, b in zip(y, k3, strict=True)])
    h6 = h / 6.0
    return [a + h6 * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4, strict=True)]

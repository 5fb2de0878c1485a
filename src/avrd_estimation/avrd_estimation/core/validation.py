"""Input checks shared by both filters: each returns ``""`` when the input is usable, else the reason.

Why separate: the filters must never let bad input touch their state (docs/seed-digest.md §4.4 INCORP stops the run on a
singular P; here we refuse the input instead and carry on), and both filters need the same tests.
"""
from __future__ import annotations

import numpy as np

from avrd_common import quaternion as qt


def check_vector(v: object, n: int, name: str) -> str:
    """A finite float vector of length ``n``."""
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        return f"{name} is not numeric"
    if a.shape != (n,):
        return f"{name} has shape {a.shape}, expected ({n},)"
    if not np.isfinite(a).all():
        return f"{name} contains NaN or inf"
    return ""


def check_unit_quaternion(q: object, tol: float, name: str = "quaternion") -> str:
    """A finite 4-vector with | |q| − 1 | ≤ tol."""
    reason = check_vector(q, 4, name)
    if reason:
        return reason
    n = qt.norm(np.asarray(q, dtype=float))
    if abs(n - 1.0) > tol:
        return f"{name} is not unit (|q| = {n:.6g}, tolerance {tol:g})"
    return ""


def check_spd(m: object, n: int, name: str, rel_sym_tol: float = 1e-9) -> str:
    """A finite, symmetric (to ``rel_sym_tol`` of its largest element) positive-definite n×n matrix."""
    try:
        a = np.asarray(m, dtype=float)
    except (TypeError, ValueError):
        return f"{name} is not numeric"
    if a.shape != (n, n):
        return f"{name} has shape {a.shape}, expected ({n}, {n})"
    if not np.isfinite(a).all():
        return f"{name} contains NaN or inf"
    scale = float(np.abs(a).max()) or 1.0
    if np.abs(a - a.T).max() > rel_sym_tol * scale:
        return f"{name} is not symmetric"
    try:
        np.linalg.cholesky(0.5 * (a + a.T))
    except np.linalg.LinAlgError:
        return f"{name} is not positive definite"
    return ""


def check_stamp(t: object, epoch: float, tol: float, already_updated: bool) -> str:
    """The measurement must be stamped at the filter's epoch (lockstep), once."""
    try:
        tf = float(t)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return "stamp is not a number"
    if not np.isfinite(tf):
        return "stamp is not finite"
    if tf < epoch - tol:
        return f"out-of-order stamp t={tf:.6f} s before the filter epoch {epoch:.6f} s"
    if tf > epoch + tol:
        return f"stamp t={tf:.6f} s is not the filter epoch {epoch:.6f} s (propagation missing)"
    if already_updated:
        return f"duplicate measurement at epoch {epoch:.6f} s"
    return ""

"""Small statistics every analysis shares: χ² quantiles, the Wilson interval, quartiles.

Why here: the filter checks, the campaign summaries and the reports all need them, and each had its own copy.
``chi2_ppf`` goes through scipy.special instead of scipy.stats (about 0.8 s less start-up per process).
"""
from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
from scipy.special import chdtri, ndtri

Z95 = float(ndtri(0.975))
"""Two-sided 95 % normal quantile, 1.959964."""


def chi2_ppf(probability: float, dof: float) -> float:
    """Quantile of the chi-square distribution: P(X ≤ x) = probability, equal to scipy.stats.chi2.ppf."""
    if not 0.0 < probability < 1.0:
        raise ValueError(f"probability must be in (0, 1), got {probability!r}")
    return float(chdtri(dof, 1.0 - probability))


def chi2_band(samples: int, dof: int, level: float = 0.95) -> tuple[float, float]:
    """Two-sided χ² band for the average of ``samples`` independent χ²(dof) values (NEES/NIS tests)."""
    a = 0.5 * (1.0 - level)
    n = samples * dof
    return chi2_ppf(a, n) / samples, chi2_ppf(1.0 - a, n) / samples


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion k/n (95 % by default).

    Why Wilson: with tens of runs per cell and rates near 0 or 1 the normal (Wald) interval collapses to zero
    width or leaves [0, 1]; Wilson's does not. Raises ValueError for non-integer counts, k < 0, k > n or a
    non-positive z; n = 0 gives the uninformative (0.0, 1.0).
    """
    try:
        integral = not isinstance(k, bool) and not isinstance(n, bool) and int(k) == k and int(n) == n
    except (TypeError, ValueError, OverflowError):
        integral = False
    if not integral:
        raise ValueError(f"wilson_interval needs integer counts, got k={k!r}, n={n!r}")
    k, n = int(k), int(n)
    if n < 0 or k < 0 or k > n:
        raise ValueError(f"wilson_interval needs 0 <= k <= n, got k={k}, n={n}")
    if n == 0:
        return 0.0, 1.0
    lo, hi = wilson_from_share(k / n, n, z)
    # exact at the ends (rounding can leave 1e-17 instead of 0)
    return (0.0 if k == 0 else lo), (1.0 if k == n else hi)


def wilson_from_share(p: float, n: float, z: float = Z95) -> tuple[float, float]:
    """Wilson interval of a share ``p`` observed over ``n`` samples; ``n`` may be an effective size (n / deff).

    ``centre = (p + z²/2n) / (1 + z²/n)``, ``half = z / (1 + z²/n) · sqrt(p(1 − p)/n + z²/4n²)``.
    """
    if not (math.isfinite(z) and z > 0.0):
        raise ValueError(f"wilson interval needs a positive finite z, got {z!r}")
    if not (n > 0 and math.isfinite(n) and 0.0 <= p <= 1.0):
        raise ValueError(f"wilson interval needs 0 <= p <= 1 and n > 0, got p={p!r}, n={n!r}")
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2.0 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def quartiles(values: Iterable[float]) -> tuple[float | None, float | None, float | None]:
    """(median, 25th, 75th percentile) of the values (numpy's linear interpolation); Nones when empty."""
    v = np.asarray(list(values), dtype=float)
    if v.size == 0:
        return None, None, None
    p25, p50, p75 = np.percentile(v, [25.0, 50.0, 75.0])
    return float(p50), float(p25), float(p75)

"""Chi-square quantiles without importing scipy.stats (about 0.8 s of start-up per process here)."""
from __future__ import annotations

from scipy.special import chdtri


def chi2_ppf(probability: float, dof: int) -> float:
    """Quantile of the chi-square distribution: P(X ≤ x) = probability, equal to scipy.stats.chi2.ppf."""
    if not 0.0 < probability < 1.0:
        raise ValueError(f"probability must be in (0, 1), got {probability!r}")
    return float(chdtri(dof, 1.0 - probability))

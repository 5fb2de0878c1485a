"""Closed-loop consistency of the two filters, from what a run actually produced (estimate vs truth, per cycle).

A filter check whose measurements are drawn from R itself is a matched test: it cannot show a sensor whose
errors differ from R, or an effect the filter does not model. This module judges the filters in closed loop
instead, from a run's per-cycle trajectory (avrd_bringup.trajectory: the truth, the estimates and their
covariances at each measurement epoch, the NIS of each update), for any engine:

* **position NEES** e_rᵀ P_rr⁻¹ e_r (3 dof, e_r = r̂ − r) at every cycle, and the truth inside the 3σ
  ellipsoid (NEES ≤ χ²₃(0.9973) = 14.16) — the share a consistent filter reaches is 0.9973;
* **attitude NEES** of the rotation error (3 dof: the vector part of q̂*⊙q with the matching block of the
  body-frame covariance, :func:`avrd_estimation.core.attitude_filter.attitude_error`) on the cycles whose
  estimate is valid (converged);
* **NIS** of the updates that were used (3 dof each filter), as the filters computed it;
* the worst errors: position (m) and attitude (deg).

Means come with the two-sided 95 % χ² band of their own sample size (independent samples assumed; successive
cycles are correlated, so the bands are narrower than an honest one: a mean inside is a good sign, a mean far
outside is a defect).
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from avrd_common.stats import chi2_band, chi2_ppf
from avrd_estimation.core.attitude_filter import attitude_error

P_3SIGMA = math.erf(3.0 / math.sqrt(2.0))
INSIDE_3SIGMA_3DOF = chi2_ppf(P_3SIGMA, 3)


def cycle_statistics(traj: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """Per-cycle NEES (position, attitude) and the NIS of the used updates, from one trajectory."""
    n = len(traj["t"])
    pos_nees = np.full(n, np.nan)
    att_nees = np.full(n, np.nan)
    err_pos = np.linalg.norm(np.asarray(traj["est_pos"]) - np.asarray(traj["chase_pos"]), axis=1)
    for k in range(n):
        p = np.asarray(traj["est_pos_cov"][k], dtype=float)
        e = np.asarray(traj["est_pos"][k]) - np.asarray(traj["chase_pos"][k])
        if np.all(np.isfinite(p)) and np.all(np.isfinite(e)):
            try:
                pos_nees[k] = float(e @ np.linalg.solve(p, e))
            except np.linalg.LinAlgError:
                pass
        if "est_att" in traj and bool(traj["att_valid"][k]) and np.all(np.isfinite(traj["est_att"][k])):
            ea, pa = attitude_error(traj["est_att"][k], traj["est_att_cov"][k], traj["target_q"][k],
                                    traj["target_L"][k])
            try:
                att_nees[k] = float(ea[:3] @ np.linalg.solve(pa[:3, :3], ea[:3]))
            except np.linalg.LinAlgError:
                pass
    pos_used = np.asarray(traj["pos_used"], dtype=bool)
    att_used = np.asarray(traj["att_used"], dtype=bool) if "att_used" in traj else np.zeros(n, dtype=bool)
    att_err = np.asarray(traj["att_error_deg"], dtype=float) if "att_error_deg" in traj else np.full(n, np.nan)
    att_err = np.where(np.asarray(traj["att_valid"], dtype=bool), att_err, np.nan) if "att_valid" in traj else att_err
    return {"pos_nees": pos_nees, "att_nees": att_nees,
            "pos_nis": np.asarray(traj["pos_nis"], dtype=float)[pos_used],
            "att_nis": np.asarray(traj["att_nis"], dtype=float)[att_used],
            "pos_error_m": err_pos, "att_error_deg": att_err}


def _mean(x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return float(np.mean(x)) if x.size else None


def _band(x: np.ndarray, dof: int = 3) -> list[float] | None:
    n = int(np.sum(np.isfinite(x)))
    return list(chi2_band(n, dof)) if n else None


def summarise(stats: Iterable[Mapping[str, np.ndarray]]) -> dict[str, Any]:
    """Pool the per-cycle statistics of one or more runs into means, bands, coverage and worst errors."""
    pooled: dict[str, np.ndarray] = {}
    for s in stats:
        for k, v in s.items():
            pooled[k] = np.concatenate([pooled.get(k, np.zeros(0)), np.asarray(v, dtype=float)])
    out: dict[str, Any] = {}
    for key in ("pos_nees", "att_nees", "pos_nis", "att_nis"):
        x = pooled.get(key, np.zeros(0))
        mean, band = _mean(x), _band(x)
        out[key] = mean
        out[f"{key}_band"] = band
        out[f"{key}_samples"] = int(np.sum(np.isfinite(x)))
        out[f"{key}_in_band"] = bool(mean is not None and band is not None and band[0] <= mean <= band[1])
    for key, name in (("pos_nees", "pos_inside_3sigma"), ("att_nees", "att_inside_3sigma")):
        x = pooled.get(key, np.zeros(0))
        x = x[np.isfinite(x)]
        out[name] = float(np.mean(x <= INSIDE_3SIGMA_3DOF)) if x.size else None
    out["inside_3sigma_expected"] = P_3SIGMA
    pe, ae = pooled.get("pos_error_m", np.zeros(0)), pooled.get("att_error_deg", np.zeros(0))
    out["max_position_error_m"] = float(np.nanmax(pe)) if np.any(np.isfinite(pe)) else None
    out["max_attitude_error_deg"] = float(np.nanmax(ae)) if np.any(np.isfinite(ae)) else None
    return out


def run_metrics(traj: Mapping[str, Any]) -> dict[str, float | None]:
    """The five figures ``./avrd run --json`` reports for one run."""
    s = summarise([cycle_statistics(traj)])
    return {"max_position_error_m": s["max_position_error_m"], "max_attitude_error_deg": s["max_attitude_error_deg"],
            "mean_nis_position": s["pos_nis"], "mean_nis_attitude": s["att_nis"],
            "inside_3sigma_fraction": s["pos_inside_3sigma"]}


def closed_loop_check(scenarios: Iterable[tuple[dict[str, Any], Any]], engine: str = "pure",
                      progress: Any = None) -> dict[str, Any]:
    """Run each (label, Scenario) and pool the consistency of both filters over all runs, and per label.

    ``engine`` "pure" (the cores, bit-identical to the graph) or "graph" (the ROS graph in one process, read
    back from its bag). Returns the pooled summary, one summary per label (``cells``) and per run (``runs``).
    """
    import tempfile

    from .. import pipeline, runner
    from ..trajectory import from_bag, from_history

    per_run, by_label = [], {}
    for label, sc in scenarios:
        meta = {"outcome": None, "profile": sc.profile, "axis": str(sc.target.tumble_axis),
                "rate_deg_h": sc.target.tumble_rate_deg_h, "seed": sc.seed}
        if engine == "pure":
            r = pipeline.run_pure(sc, record=True)
            traj = from_history(r.history or [], meta)
        else:
            with tempfile.TemporaryDirectory() as tmp:
                r = runner.run(sc, mode="single", bag_dir=f"{tmp}/bag")
                traj = from_bag(f"{tmp}/bag", meta)
        stats = cycle_statistics(traj)
        key = tuple(sorted(label.items()))
        by_label.setdefault(key, []).append(stats)
        per_run.append({**label, "seed": sc.seed, "outcome": r.outcome.value, "sim_time_s": r.sim_time_s,
                        **run_metrics(traj)})
        if progress:
            progress(per_run[-1])
    cells = [{**dict(k), **summarise(v)} for k, v in by_label.items()]
    return {"pooled": summarise([s for v in by_label.values() for s in v]), "cells": cells, "runs": per_run}

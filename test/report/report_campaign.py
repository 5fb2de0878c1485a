"""A small fixed campaign written by the tests themselves (2 profiles × 2 rates × 3 runs, one failed run,
two tiny synthetic trajectories), so the report's numbers can be recomputed independently."""
from __future__ import annotations

import json
import pathlib

import numpy as np
from scipy.spatial.transform import Rotation

from avrd_common.constants import N_THRUSTERS


def _row(profile, axis, rate, index, outcome, t, fuel, mis=None, status="ok", traj=None, error=""):
    run_id = f"{profile}-{axis}-{rate}-{index:03d}"
    return {
        "run_id": run_id, "profile": profile, "axis": axis, "rate_deg_h": float(rate), "index": index,
        "seed": 1000 + index, "status": status, "error": error, "outcome": outcome, "sim_time_s": t,
        "fuel_used_kg": fuel, "misalignment_deg": mis, "closing_speed_mps": 0.1, "lateral_miss_m": 0.05,
        "wall_time_s": 30.0 + index, "trajectory": traj, "worker_pid": 4242, "worker_rss_mb": 150.0 + index,
        "replay": f"./avrd run --profile {profile} --seed {1000 + index}",
    }


ROWS = [
    # new system, 1000 deg/h: two docked (pitch), one crashed (yaw), one failed run (software)
    _row("phase3", "pitch", 1000, 0, "docked", 190.0, 28.0, 3.0, traj="traj/phase3-pitch-1000-000.npz"),
    _row("phase3", "pitch", 1000, 1, "docked", 204.0, 31.0, 5.0),
    _row("phase3", "yaw", 1000, 2, "crashed", 150.0, 20.0, traj="traj/phase3-yaw-1000-002.npz"),
    _row("phase3", "pitch", 1000, 3, None, None, None, status="failed",
         error="Traceback (most recent call last):\n  ...\nRuntimeError: estimator diverged"),
    # new system, 2000 deg/h: one docked in time, one docked late (> 280 s), one time limit
    _row("phase3", "pitch", 2000, 0, "docked", 270.0, 50.0, 4.0),
    _row("phase3", "yaw", 2000, 1, "docked", 290.0, 60.0, 6.0),
    _row("phase3", "yaw", 2000, 2, "time_limit", 280.0, 70.0),
    # old system, 1000 deg/h
    _row("phase2", "pitch", 1000, 0, "docked", 230.0, 55.0, 20.0),
    _row("phase2", "pitch", 1000, 1, "fuel_exhausted", 260.0, 100.0),
    _row("phase2", "yaw", 1000, 2, "docked", 220.0, 50.0, 30.0),
    # old system, 2000 deg/h: never docks
    _row("phase2", "pitch", 2000, 0, "time_limit", 280.0, 80.0),
    _row("phase2", "yaw", 2000, 1, "time_limit", 280.0, 75.0),
    _row("phase2", "yaw", 2000, 2, "crashed", 120.0, 40.0),
]

CAMPAIGN = {
    "profiles": ["phase2", "phase3"], "rates": [1000, 2000, 3000], "axes": ["pitch", "yaw"], "runs": 3,
    "campaign_seed": 7, "workers": 2, "scheduler": None, "started": "2026-05-09T10:00:00",
    "finished": "2026-05-09T10:06:30", "wall_time_s": 390.0,
    "machine": {"cores": 2, "memory_gb": 8.0, "python": "3.11.7", "platform": "Linux-test"},
    "time_limit_s": 300.0, "command": "./avrd campaign --runs 3",
}


def synthetic_trajectory(path: pathlib.Path, outcome: str, n: int = 40, seed: int = 0) -> None:
    """A chase flying in from 90 m along -x to the docking tip of a target pitching about y."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 37.0 / 30.0
    angle = np.deg2rad(1000.0 / 3600.0) * t
    target_q = Rotation.from_rotvec(np.outer(angle, [0.0, 1.0, 0.0])).as_quat()
    s = np.linspace(0.0, 1.0, n)[:, None]
    chase_pos = (1 - s) * np.array([-90.0, 5.0, 3.0]) + s * np.array([-5.75, 0.0, 0.0])
    est_pos = chase_pos + rng.normal(0.0, 0.3, (n, 3))
    cov = np.repeat(np.diag([0.09, 0.04, 0.04])[None], n, axis=0)
    meas_valid = (np.arange(n) // 5) % 2 == 0
    firing = np.where(rng.random((n, N_THRUSTERS)) < 0.2, rng.uniform(0.0, 1.0, (n, N_THRUSTERS)), 0.0)
    np.savez_compressed(
        path, t=t, chase_pos=chase_pos, chase_vel=np.gradient(chase_pos, t, axis=0), chase_q=target_q,
        target_q=target_q, est_pos=est_pos, est_pos_cov=cov, meas_valid=meas_valid,
        fuel_used=np.linspace(0.0, 28.0, n), firing=firing, tip_range=np.linalg.norm(chase_pos, axis=1),
        outcome=np.array(outcome), profile=np.array("phase3"), axis=np.array("pitch"),
        rate_deg_h=np.array(1000.0), seed=np.array(seed),
    )


def write_campaign(d: pathlib.Path, rows=ROWS, campaign=CAMPAIGN, trajectories: bool = True) -> pathlib.Path:
    d.mkdir(parents=True, exist_ok=True)
    if campaign is not None:
        (d / "campaign.json").write_text(json.dumps(campaign))
    with open(d / "results.jsonl", "w") as fh:
        for r in rows:
            fh.write(json.dumps(r) + "\n")
    if trajectories:
        (d / "traj").mkdir(exist_ok=True)
        synthetic_trajectory(d / "traj" / "phase3-pitch-1000-000.npz", "docked", seed=1)
        synthetic_trajectory(d / "traj" / "phase3-yaw-1000-002.npz", "crashed", seed=2)
    return d

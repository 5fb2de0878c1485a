"""Per-cycle trajectory of one docking run, in the campaign's ``traj/<run_id>.npz`` format.

One row per decision cycle k = 0..N-1 (DOCK, 400), sampled at the cycle's measurement epoch (the 4th flash,
t₀ + 3/30 s, where ATITUD/MPROVE measure and the position filter's estimate is stamped):

====================  ==========  ==================================================================
key                   shape       meaning
====================  ==========  ==================================================================
t                     (N,)        s, the measurement epoch
chase_pos, chase_vel  (N, 3)      chase truth, primary frame, m and m/s
chase_q, target_q     (N, 4)      truth attitudes relative to primary, x, y, z, w (scalar last)
est_pos               (N, 3)      position filter estimate (INCORP/PROPES) at the epoch, m
est_pos_cov           (N, 3, 3)   its position block, m²
est_state, est_cov    (N, 6), (N, 6, 6)  the whole position estimate (r, v) and its covariance
pos_nis, pos_used     (N,)        the position update's NIS (NaN if none) and whether the measurement was used
target_L              (N, 3)      target angular momentum truth, primary frame, N·m·s
est_att, est_att_cov  (N, 7), (N, 7, 7)  attitude filter estimate (q, L) and covariance (NaN without the filter)
att_nis, att_used     (N,)        the attitude update's NIS and use
att_valid             (N,)        bool: the attitude estimate is valid (converged)
att_error_deg         (N,)        angle between the attitude estimate and the truth, deg (NaN without the filter)
meas_valid            (N,)        bool: the image interpretation produced a valid measurement
fuel_used             (N,)        kg burnt before the epoch
firing                (N, 14)     s, the durations of thruster command k (0 = off)
tip_range             (N,)        m, distance between the docking fixture tips (RunStatus.range)
outcome, profile,     ()          scalars: str, str, str, float, int
axis, rate_deg_h, seed
====================  ==========  ==================================================================

Two sources give the same arrays: :func:`from_history` (``pipeline.run_pure(..., record=True).history``) and
:func:`from_bag` (the graph's MCAP, decoded with :func:`avrd_bringup.bagread.read_bag`).

Choices (the seed report has no such file; these keep both engines bit-comparable):

* ``fuel_used[k]`` is ``mass[0] − mass[k]`` from the chase truth at the epoch (cycle 0 flashes before any
  command, so ``mass[0]`` is the initial mass). The graph's ``ChaseState.fuel_used`` is taken at the command
  change (t₀ + 22/30 s) instead, 19/30 s later, with the previous command still firing.
* ``tip_range[k]`` is RunStatus.range's quantity, |chase tip − target tip| with tip = position + A(q)ᵀ·tip_body
  (geometry.CHASE_DOCKING_TIP / TARGET_DOCKING_TIP), computed from the epoch truth rather than read from the
  status message, which the sim stamps at the command change.
* Cycles: the pure pipeline records a cycle only when the truth had no outcome after ``begin_cycle``; the graph
  publishes that terminal cycle's truth anyway. :func:`from_bag` drops it (final sim time before the cycle's
  command change, or a time limit reached exactly there) so both engines give the same N. A missing message of
  a kept cycle (an aborted graph run) gives NaN estimates, ``meas_valid`` False and zero firing.
"""
from __future__ import annotations

import os
import pathlib
import tempfile
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from avrd_common import constants as c
from avrd_common import geometry as geo
from avrd_common import rigid_body as rb
from avrd_common import topics as tp
from avrd_common.constants import N_THRUSTERS

from .results import CycleRecord

ARRAY_KEYS: dict[str, tuple[int, ...]] = {
    "t": (),
    "chase_pos": (3,),
    "chase_vel": (3,),
    "chase_q": (4,),
    "target_q": (4,),
    "est_pos": (3,),
    "est_pos_cov": (3, 3),
    "est_state": (6,),
    "est_cov": (6, 6),
    "pos_nis": (),
    "pos_used": (),
    "target_L": (3,),
    "est_att": (7,),
    "est_att_cov": (7, 7),
    "att_nis": (),
    "att_used": (),
    "att_valid": (),
    "att_error_deg": (),
    "meas_valid": (),
    "fuel_used": (),
    "fuel_translation": (),
    "fuel_attitude": (),
    "firing": (N_THRUSTERS,),
    "tip_range": (),
}
"""Per-cycle arrays and the shape of one row (the array is ``(N, *shape)``)."""

SCALAR_KEYS = ("outcome", "profile", "axis", "rate_deg_h", "seed")
BAG_TOPICS = {tp.CHASE_TRUTH, tp.TARGET_TRUTH, tp.POSITION_ESTIMATE, tp.ATTITUDE_ESTIMATE, tp.MEASUREMENT,
              tp.THRUSTER_COMMAND, tp.RUN_STATUS, tp.GUIDANCE_STATUS}
BOOL_KEYS = ("meas_valid", "pos_used", "att_used", "att_valid")
EPOCH_TO_COMMAND_S = c.COMMAND_OFFSET - c.MEASUREMENT_OFFSET
_TOL = 1e-6  # s; header stamps are integer nanoseconds


def tip_range(chase_pos: np.ndarray, chase_q: np.ndarray, target_q: np.ndarray) -> np.ndarray:
    """|chase tip − target tip| per row (the sim's RunStatus.range), vectorised over (N, ·) arrays."""
    chase_pos = np.asarray(chase_pos, dtype=float).reshape(-1, 3)
    if len(chase_pos) == 0:
        return np.zeros(0)
    return rb.tip_distance(chase_pos, np.asarray(chase_q, dtype=float).reshape(-1, 4),
                           np.asarray(target_q, dtype=float).reshape(-1, 4), geo.CHASE_DOCKING_TIP,
                           geo.TARGET_DOCKING_TIP)


def _meta(meta: Mapping[str, Any]) -> dict[str, np.ndarray]:
    missing = [k for k in SCALAR_KEYS if k not in meta]
    if missing:
        raise ValueError(f"trajectory metadata misses {missing}")
    return {
        "outcome": np.array(str(meta["outcome"] or "")),
        "profile": np.array(str(meta["profile"])),
        "axis": np.array(str(meta["axis"])),
        "rate_deg_h": np.array(float(meta["rate_deg_h"])),
        "seed": np.array(int(meta["seed"]), dtype=np.int64),
    }


def _attitude_error_deg(est_att: np.ndarray, target_q: np.ndarray) -> np.ndarray:
    """Rotation angle between estimated and true target attitude per row, deg (NaN where no estimate)."""
    q_est = np.asarray(est_att, dtype=float)[:, :4]
    q_true = np.asarray(target_q, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        dot = np.abs(np.sum(q_est * q_true, axis=1)) / (np.linalg.norm(q_est, axis=1) * np.linalg.norm(q_true, axis=1))
    return np.degrees(2.0 * np.arccos(np.clip(dot, 0.0, 1.0)))


def _finish(rows: dict[str, np.ndarray], meta: Mapping[str, Any]) -> dict[str, np.ndarray]:
    rows["att_error_deg"] = _attitude_error_deg(rows["est_att"], rows["target_q"])
    mass = rows.pop("mass")
    rows["fuel_used"] = (mass[0] - mass) if len(mass) else np.zeros(0)
    rows["tip_range"] = tip_range(rows["chase_pos"], rows["chase_q"], rows["target_q"])
    rows.update(_meta(meta))
    return rows


def _allocate(n: int) -> dict[str, np.ndarray]:
    rows = {k: np.full((n, *shape), np.nan) for k, shape in ARRAY_KEYS.items()
            if k not in (*BOOL_KEYS, "fuel_used", "tip_range", "firing", "att_error_deg")}
    for k in BOOL_KEYS:
        rows[k] = np.zeros(n, dtype=bool)
    rows["firing"] = np.zeros((n, N_THRUSTERS))
    rows["fuel_translation"] = np.zeros(n)
    rows["fuel_attitude"] = np.zeros(n)
    rows["mass"] = np.full(n, np.nan)
    return rows


def from_history(history: Sequence[CycleRecord], meta: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """Arrays from ``run_pure(record=True).history``."""
    rows = _allocate(len(history))
    for k, h in enumerate(history):
        chase, target = h.truth.chase, h.truth.target
        rows["t"][k] = chase.t
        rows["chase_pos"][k] = chase.position
        rows["chase_vel"][k] = chase.velocity
        rows["chase_q"][k] = chase.attitude
        rows["target_q"][k] = target.attitude
        rows["mass"][k] = chase.mass
        rows["target_L"][k] = target.angular_momentum
        rows["meas_valid"][k] = bool(h.measurement.valid)
        _estimates(rows, k, h.position.state, h.position.cov, h.position.nis, h.position.measurement_used)
        if h.attitude is not None:
            _attitude(rows, k, h.attitude.state, h.attitude.cov, h.attitude.nis, h.attitude.measurement_used,
                      h.attitude.valid)
        rows["firing"][k] = np.asarray(h.command.durations, dtype=float)
        rows["fuel_translation"][k] = float(getattr(h.status, "fuel_translation_kg", 0.0) or 0.0)
        rows["fuel_attitude"][k] = float(getattr(h.status, "fuel_attitude_kg", 0.0) or 0.0)
    return _finish(rows, meta)


def _estimates(rows: dict[str, np.ndarray], k: int, state, cov, nis: float, used: bool) -> None:
    x = np.asarray(state, dtype=float).reshape(6)
    p = np.asarray(cov, dtype=float).reshape(6, 6)
    rows["est_state"][k], rows["est_cov"][k] = x, p
    rows["est_pos"][k], rows["est_pos_cov"][k] = x[:3], p[:3, :3]
    rows["pos_nis"][k], rows["pos_used"][k] = float(nis), bool(used)


def _attitude(rows: dict[str, np.ndarray], k: int, state, cov, nis: float, used: bool, valid: bool) -> None:
    rows["est_att"][k] = np.asarray(state, dtype=float).reshape(7)
    rows["est_att_cov"][k] = np.asarray(cov, dtype=float).reshape(7, 7)
    rows["att_nis"][k], rows["att_used"][k], rows["att_valid"][k] = float(nis), bool(used), bool(valid)


def _sec(stamp) -> float:
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def _by_cycle(messages: list) -> dict[int, Any]:
    out: dict[int, Any] = {}
    for _t, m in messages:
        out.setdefault(int(m.cycle), m)  # the lockstep publishes once per cycle; keep the first
    return out


def _kept_cycles(chase: dict[int, Any], statuses: list) -> list[int]:
    cycles = sorted(chase)
    final = next((m for _t, m in reversed(statuses) if m.state != "running"), None)
    if cycles and final is not None:
        last = cycles[-1]
        command_change = _sec(chase[last].header.stamp) + EPOCH_TO_COMMAND_S
        end = float(final.sim_time)
        if end < command_change - _TOL or (final.outcome == "time_limit" and end <= command_change + _TOL):
            cycles.pop()
    return cycles


def from_bag(bag_dir: pathlib.Path | str, meta: Mapping[str, Any], bag: dict[str, list] | None = None
             ) -> dict[str, np.ndarray]:
    """Arrays from a graph run's bag (``bag``: an already decoded ``read_bag`` result, to avoid reading twice)."""
    if bag is None:
        from .bagread import read_bag

        bag = read_bag(bag_dir, topics=BAG_TOPICS)
    chase = _by_cycle(bag.get(tp.CHASE_TRUTH, []))
    target = _by_cycle(bag.get(tp.TARGET_TRUTH, []))
    meas = _by_cycle(bag.get(tp.MEASUREMENT, []))
    pos = _by_cycle(bag.get(tp.POSITION_ESTIMATE, []))
    att = _by_cycle(bag.get(tp.ATTITUDE_ESTIMATE, []))
    cmd = _by_cycle(bag.get(tp.THRUSTER_COMMAND, []))
    status = _by_cycle(bag.get(tp.GUIDANCE_STATUS, []))
    cycles = [k for k in _kept_cycles(chase, bag.get(tp.RUN_STATUS, [])) if k in target]
    rows = _allocate(len(cycles))
    for i, k in enumerate(cycles):
        ch, tg = chase[k], target[k]
        rows["t"][i] = _sec(ch.header.stamp)
        rows["chase_pos"][i] = (ch.position.x, ch.position.y, ch.position.z)
        rows["chase_vel"][i] = (ch.velocity.x, ch.velocity.y, ch.velocity.z)
        rows["chase_q"][i] = (ch.attitude.x, ch.attitude.y, ch.attitude.z, ch.attitude.w)
        rows["target_q"][i] = (tg.attitude.x, tg.attitude.y, tg.attitude.z, tg.attitude.w)
        rows["target_L"][i] = (tg.angular_momentum.x, tg.angular_momentum.y, tg.angular_momentum.z)
        rows["mass"][i] = ch.mass
        if k in meas:
            rows["meas_valid"][i] = bool(meas[k].valid)
        if k in pos:
            m = pos[k]
            _estimates(rows, i, m.state, m.covariance, m.nis, m.measurement_used)
        if k in att:
            m = att[k]
            _attitude(rows, i, m.state, m.covariance, m.nis, m.measurement_used, m.valid)
        if k in cmd:
            rows["firing"][i] = np.asarray(cmd[k].durations, dtype=float)
        if k in status:
            detail = _detail(status[k])
            rows["fuel_translation"][i] = float(detail.get("fuel_translation_kg", 0.0) or 0.0)
            rows["fuel_attitude"][i] = float(detail.get("fuel_attitude_kg", 0.0) or 0.0)
    return _finish(rows, meta)


def _detail(msg: Any) -> dict[str, Any]:
    """The JSON ``detail`` of a GuidanceStatus message ({} when absent or unreadable: an older bag)."""
    import json

    try:
        out = json.loads(getattr(msg, "detail", "") or "{}")
    except ValueError:
        return {}
    return out if isinstance(out, dict) else {}


def time_hidden(traj: Mapping[str, Any]) -> tuple[float, float]:
    """(total, longest stretch) of time without a valid measurement of the aid, s (cycles × CYCLE_DT)."""
    valid = np.asarray(traj.get("meas_valid", np.zeros(0)), dtype=bool)
    total = float(np.count_nonzero(~valid)) * c.CYCLE_DT
    longest = run = 0
    for v in valid:
        run = 0 if v else run + 1
        longest = max(longest, run)
    return total, float(longest) * c.CYCLE_DT


def save(path: pathlib.Path | str, traj: Mapping[str, np.ndarray]) -> pathlib.Path:
    """``savez_compressed`` to ``path`` atomically (a crash never leaves a half-written file under that name)."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=".npz", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez_compressed(fh, **traj)
        os.replace(tmp, path)
    except BaseException:
        pathlib.Path(tmp).unlink(missing_ok=True)
        raise
    return path


def load(path: pathlib.Path | str) -> dict[str, Any]:
    """The arrays back, scalars as Python values (no pickle needed: every array is numeric, bool or str)."""
    with np.load(path, allow_pickle=False) as z:
        out: dict[str, Any] = {k: z[k] for k in z.files}
    for k in SCALAR_KEYS:
        if k in out:
            out[k] = out[k].item()
    return out


def check(traj: Mapping[str, Any]) -> list[str]:
    """Problems with a trajectory's keys and shapes (empty when it follows the format)."""
    problems = [f"missing {k}" for k in (*ARRAY_KEYS, *SCALAR_KEYS) if k not in traj]
    n = len(traj["t"]) if "t" in traj else 0
    for k, shape in ARRAY_KEYS.items():
        if k in traj and np.shape(traj[k]) != (n, *shape):
            problems.append(f"{k}: shape {np.shape(traj[k])}, expected {(n, *shape)}")
    return problems

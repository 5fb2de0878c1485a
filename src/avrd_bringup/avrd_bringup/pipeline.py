"""The same run without ROS: the pure cores chained in-process, in the order the lockstep graph runs them.

It is the limit the graph is measured against (``./avrd bench``), a quick way to use AVRD from a notebook, and
a cross-check: given the same scenario and seed it must reproduce the graph's truth trajectory exactly,
because every node is only a message adapter around these same stage objects.
"""
from __future__ import annotations

import time
from collections import defaultdict
from typing import Any

from avrd_common import constants as c
from avrd_common.profile import has_attitude_filter
from avrd_estimation.stages import make_attitude_filter, make_position_filter
from avrd_guidance.stages import make_guidance
from avrd_sim.core.lost_target import LostTargetMonitor
from avrd_sim.stage import make_truth
from avrd_vision.node import make_vision
from avrd_vision.prior import prior_from_estimate

from .scenario import Scenario


def run_pure(scenario: Scenario, record: bool = False) -> dict[str, Any]:
    """Run to an outcome; returns the summary, wall time per stage and (``record``) per-cycle histories."""
    sc = scenario.as_dict()
    truth, vision, guidance = make_truth(sc), make_vision(sc), make_guidance(sc)
    oracle = sc["guidance_mode"] == "oracle"
    with_att = has_attitude_filter(sc["profile"])
    pos_f = att_f = None
    wall: dict[str, float] = defaultdict(float)
    history: list[dict[str, Any]] = []
    prev_cmd = None
    lost = LostTargetMonitor(float(sc["run"]["lost_target_after_s"]))
    att = None
    t_start = time.perf_counter()
    while True:
        t0 = time.perf_counter()
        ci = truth.begin_cycle()
        t1 = time.perf_counter()
        wall["sim"] += t1 - t0
        if truth.outcome is not None:
            break
        if att is not None:  # as the vision node does: estimate k-1 is the pose prior of cycle k
            vision.set_attitude_prior(att.t, prior_from_estimate(att))
        meas, _ = vision.process(ci)
        t2 = time.perf_counter()
        if lost.update(meas.t, meas.valid):  # as sim_node does, before the cycle's command is applied
            truth.stop("target_lost")
            break
        wall["vision"] += t2 - t1
        if pos_f is None:
            pos_f = make_position_filter(sc, meas.t)
            att_f = make_attitude_filter(sc, meas.t) if with_att else None
        elif prev_cmd is not None:
            pos_f.on_command(prev_cmd, meas.t)
            if att_f is not None:
                att_f.on_command(prev_cmd, meas.t)
        pos = pos_f.on_measurement(meas)
        t3 = time.perf_counter()
        wall["position_filter"] += t3 - t2
        att = att_f.on_measurement(meas) if att_f is not None else None
        t4 = time.perf_counter()
        wall["attitude_filter"] += t4 - t3
        if oracle:
            epoch = ci.flashes[-1]
            cmd, status = guidance.step(ci.cycle, ci.t0 + c.COMMAND_OFFSET, epoch.chase, epoch.target), {}
        else:
            cmd, status = guidance.step(ci.cycle, ci.t0 + c.COMMAND_OFFSET, pos, att, meas)
        t5 = time.perf_counter()
        wall["guidance"] += t5 - t4
        if record:
            history.append({"cycle": ci.cycle, "truth": ci.flashes[-1], "meas": meas, "pos": pos, "att": att,
                            "cmd": cmd, "status": status})
        truth.end_cycle(cmd)
        prev_cmd = cmd
        wall["sim"] += time.perf_counter() - t5
        if truth.outcome is not None:
            break
    o = truth.outcome
    elapsed = time.perf_counter() - t_start
    cycles = truth.cycle
    result = {
        "state": "finished", "outcome": o.kind, "sim_time_s": truth.t, "fuel_used_kg": truth.fuel_used,
        "misalignment_deg": o.misalignment_deg, "closing_speed_mps": o.closing_speed_mps,
        "lateral_miss_m": o.lateral_miss_m, "cycles": cycles, "wall_time_s": elapsed,
        "realtime_factor": truth.t / elapsed if elapsed > 0 else None,
        "wall_per_cycle_by_stage_s": {k: v / max(cycles, 1) for k, v in wall.items()},
        "final_chase_position": truth.chase_truth().position.tolist(),
    }
    if record:
        result["history"] = history
    return result

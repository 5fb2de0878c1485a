"""The same run without ROS: the stages chained in-process, in the order the lockstep graph runs them.

Where to start reading the project: each cycle, the truth stage opens the cycle (four flashes), the vision
stage measures, the two filters estimate, guidance commands, and the truth stage closes the cycle with that
command — exactly the ``step`` calls the ROS nodes make, with the same inputs. Between stages each output
passes :func:`avrd_common.wire.through_wire` (times rounded to the nanosecond, as a message stamps them), so
the pure run is bit-identical to the graph in one process or many (a test checks the trajectories).

It is the limit the graph is measured against (``./avrd bench``), a quick way to use AVRD from a notebook,
and what ``./avrd campaign --engine pure`` runs. Importing it needs no ROS (a test proves it).
"""
from __future__ import annotations

import pathlib
import time
from collections import defaultdict

from avrd_common.faults import active_faults
from avrd_common.sensor_types import through_wire as wire_sensor
from avrd_common.types import FilterInput, GuidanceInput, SimInput, VisionInput
from avrd_common.wire import through_wire as wire

from .assembly import build_stages
from .results import CycleRecord, RunResult
from .scenario import Scenario


def run_pure(scenario: Scenario, record: bool = False) -> RunResult:
    """Run to an outcome; the summary, the wall time per stage and (``record``) the per-cycle history."""
    stages = build_stages(scenario)
    sim, vision, pos_f, att_f, guidance = (stages.sim, stages.vision, stages.position_filter, stages.attitude_filter,
                                           stages.guidance)
    wall: dict[str, float] = defaultdict(float)
    history: list[CycleRecord] = []
    t_start = time.perf_counter()
    out = sim.step(SimInput())
    wall["sim"] += time.perf_counter() - t_start
    att = None
    while out.end is None:
        assert out.cycle is not None
        t0 = time.perf_counter()
        ci = wire(out.cycle)
        meas = wire(vision.step(VisionInput(ci, att, history[-1].position if history else None)).measurement)
        t1 = time.perf_counter()
        cmd_prev = history[-1].command if history else None
        rf = wire_sensor(sim.rf) if sim.rf is not None else None  # the auxiliary sensors (issue 13): their topics
        accel = wire_sensor(sim.accel) if sim.accel is not None else None
        pos = wire(pos_f.step(FilterInput(meas, cmd_prev), rf, accel))
        t2 = time.perf_counter()
        att = wire(att_f.step(FilterInput(meas, cmd_prev))) if att_f is not None else None
        t3 = time.perf_counter()
        g = guidance.step(GuidanceInput(meas, pos, att, ci))
        cmd = wire(g.command)
        t4 = time.perf_counter()
        history.append(CycleRecord(ci.cycle, ci.flashes[-1], meas, pos, att, cmd, g.status))
        out = sim.step(SimInput(cmd, meas))
        t5 = time.perf_counter()
        for name, dt in (("vision", t1 - t0), ("position_filter", t2 - t1), ("attitude_filter", t3 - t2),
                         ("guidance", t4 - t3), ("sim", t5 - t4)):
            wall[name] += dt
    elapsed = time.perf_counter() - t_start
    end, truth = out.end, sim.truth
    cycles = truth.cycle
    result = RunResult(
        state="finished", outcome=end.outcome, sim_time_s=truth.t, fuel_used_kg=truth.fuel_used,
        misalignment_deg=end.misalignment_deg, closing_speed_mps=end.closing_speed_mps,
        lateral_miss_m=end.lateral_miss_m, final_range_m=end.tip_distance_m, cycles=cycles, engine="pure",
        scenario=scenario.name, seed=scenario.seed, profile=scenario.profile, guidance=scenario.guidance_mode,
        faults=active_faults(scenario.faults),
        wall_time_s=elapsed, realtime_factor=truth.t / elapsed if elapsed > 0 else None,
        wall_per_cycle_s=elapsed / max(cycles, 1),
        busy_per_cycle_ms_by_stage={k: 1e3 * v / max(cycles, 1) for k, v in wall.items()},
        final_chase_position=truth.chase_truth().position.tolist(),
        history=history if record else None,
    )
    result.set_consistency(consistency_of(history, scenario))
    return result


def _run_meta(scenario: Scenario) -> dict[str, object]:
    """The trajectory metadata the consistency figures are computed with (the outcome is not needed for them)."""
    return {"outcome": None, "profile": scenario.profile, "axis": str(scenario.target.tumble_axis),
            "rate_deg_h": scenario.target.tumble_rate_deg_h, "seed": scenario.seed}


def consistency_of_bag(bag_dir: str | pathlib.Path, scenario: Scenario,
                       bag: dict[str, list] | None = None) -> dict[str, float | None]:
    """The same figures for a graph run, from its bag (None values when the bag holds no estimate cycle); ``bag``:
    its messages already decoded (``read_bag``'s shape; the runner passes what the recorder kept)."""
    from .analysis.consistency import run_metrics
    from .trajectory import from_bag

    return run_metrics(from_bag(bag_dir, _run_meta(scenario), bag=bag))


def consistency_of(history: list[CycleRecord], scenario: Scenario) -> dict[str, float | None]:
    """The closed-loop consistency figures of a recorded history (avrd_bringup.analysis.consistency)."""
    from .analysis.consistency import run_metrics
    from .trajectory import from_history

    return run_metrics(from_history(history, _run_meta(scenario)))

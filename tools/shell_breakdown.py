#!/usr/bin/env python3
"""Where the one-process graph's overhead over the pure cores goes: each stage's own ``step`` timed inside its node,
against the same stage in the pure pipeline, in interleaved rounds (a pure run, then a ``--mode single`` run).

    ./avrd exec python tools/shell_breakdown.py [--rounds N] [--scenario nominal]

Per round it prints the pure cores and the graph's loop (ms/cycle), the stages' steps inside the nodes against
their pure time, and the rest: the ROS shell inside the node callbacks (per node: converting, building and
serialising messages, publishing, the recorder's taps) and the time outside them (executor, in-process deliveries,
runner). A diagnostic, not a benchmark (``./avrd bench`` gives the targets' figures): it wraps each node's stage
``step`` with a timer for the run, which the nodes do not do themselves.
"""
from __future__ import annotations

import argparse
import tempfile
from collections import defaultdict

NODES = (("avrd_sim.node", "SimNode", "sim"), ("avrd_vision.node", "VisionNode", "vision"),
         ("avrd_estimation.node", "PositionFilterNode", "position_filter"),
         ("avrd_estimation.node", "AttitudeFilterNode", "attitude_filter"),
         ("avrd_guidance.node", "GuidanceNode", "guidance"))


def _time_stage_steps(spent: dict[str, float]) -> None:
    """Have every node created from now on time its stage's ``step`` into ``spent[stage name]`` (s)."""
    import importlib

    from avrd_bringup.bench import timed

    for module, cls_name, key in NODES:
        cls = getattr(importlib.import_module(module), cls_name)
        init = cls.__init__

        def timed_init(self, *args, _init=init, _key=key, **kwargs):
            _init(self, *args, **kwargs)
            stage = getattr(self, "stage", None) or self.guidance  # guidance's node calls its stage .guidance
            stage.step = timed(stage.step, spent, _key)

        cls.__init__ = timed_init


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--scenario", default="nominal")
    args = parser.parse_args()
    from avrd_bringup import pipeline, runner
    from avrd_bringup.scenario import load

    sc = load(args.scenario)
    spent: dict[str, float] = defaultdict(float)
    _time_stage_steps(spent)
    pipeline.run_pure(sc)
    with tempfile.TemporaryDirectory() as tmp:
        runner.run(sc, mode="single", bag_dir=f"{tmp}/warm-up")
        for i in range(args.rounds):
            pure = pipeline.run_pure(sc)
            spent.clear()
            run = runner.run(sc, mode="single", bag_dir=f"{tmp}/{i}")
            cycles = max(run.cycles or 1, 1)
            ms = {k: 1e3 * v / cycles for k, v in spent.items()}
            pure_stages = pure.busy_per_cycle_ms_by_stage
            busy = run.busy_per_cycle_ms_by_stage or {}
            pure_ms, loop_ms = 1e3 * pure.wall_time_s / cycles, 1e3 * (run.loop_wall_s or float("nan")) / cycles
            in_nodes, steps = sum(busy.values()), sum(ms.values())
            print(f"round {i + 1}: pure {pure_ms:.2f} ms/cycle, graph loop {loop_ms:.2f} ({loop_ms / pure_ms:.2f}x)")
            print(f"  stage steps in the nodes {steps:.2f} (pure {sum(pure_stages.values()):.2f}; each, graph/pure: "
                  + ", ".join(f"{k} {ms.get(k, 0.0):.3f}/{v:.3f}" for k, v in pure_stages.items()) + ")")
            print(f"  shell in the callbacks {in_nodes - steps:.2f} ("
                  + ", ".join(f"{n.removesuffix('_node')} {b - ms.get(n.removesuffix('_node'), 0.0):.2f}"
                              for n, b in busy.items())
                  + f"; messages {run.messaging_per_cycle_ms}), outside them {loop_ms - in_nodes:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

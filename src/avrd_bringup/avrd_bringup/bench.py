"""``./avrd bench``: how fast the graph runs against the pure cores, measured in one go on this machine.

Prints, for one scenario (nominal by default): the real-time factor (sim s per wall s) of the pure cores
(no ROS), of the graph in one process and in one process per node — for the whole run and for the
lockstep loop alone (start-up and shutdown excluded) — the wall time per cycle by stage, and the graph's
overhead as a ratio to the pure cores. The runs go in interleaved rounds (pure, one process, one process per
node), all in this process, and a graph's ratio is the median over the rounds of its loop time divided by the pure
run of the same round: the machine's drift hits both sides of each ratio alike. Also: the pure vision stage's time
per cycle split into camera (rendering), centroids and interpretation, and campaign throughput (a tiny
``short_oracle`` graph campaign, and a nominal one).

Targets (issue 14 §4, :data:`TARGETS`): graph single ≥ 150× real time for the whole run and ≤ 1.3× the pure cores,
one process per node ≥ 60× for the whole run, the pure vision stage ≤ 2 ms per cycle, a nominal campaign ≥ 60
runs/min. Each is judged on the figures of this very run (``targets``); for each one missed, ``bounded_by`` says,
from the same figures, what bounds it (printed as ``bounded by:`` lines).

``--json`` prints the whole measurement with, first, the headline figures flat (:data:`HEADLINE`) so a script or a
CI check reads them without knowing the nested layout: ``startup_multi_s`` is the multi run's wall time minus its
lockstep loop (starting the node processes, discovery, and the shutdown after the final status).
"""
from __future__ import annotations

import math
import tempfile
import time
from typing import Any

HEADLINE = ("rtf_pure", "rtf_single_full", "rtf_multi_full", "rtf_single_loop", "rtf_multi_loop",
            "graph_over_pure_single", "graph_over_pure_multi", "startup_single_s", "startup_multi_s",
            "campaign_runs_per_min", "vision_pure_ms_per_cycle", "campaign_nominal_runs_per_min",
            "campaign_nominal_graph_runs_per_min")
"""The flat fields of ``./avrd bench --json`` (RTF = sim s per wall s; graph ÷ pure by loop time).
``campaign_runs_per_min``: the ``short_oracle`` graph campaign; ``campaign_nominal_runs_per_min``: the nominal one
(the campaign's default scenario and engine, ``pure``); ``campaign_nominal_graph_runs_per_min``: the same with
``--engine graph``."""

TARGETS: dict[str, tuple[str, str, float]] = {
    # name: (headline figure, ">=" or "<=", bound)
    "single_rtf_full": ("rtf_single_full", ">=", 150.0),
    "single_over_pure": ("graph_over_pure_single", "<=", 1.3),
    "multi_rtf_full": ("rtf_multi_full", ">=", 60.0),
    "vision_ms_per_cycle": ("vision_pure_ms_per_cycle", "<=", 2.0),
    "campaign_nominal_runs_per_min": ("campaign_nominal_runs_per_min", ">=", 60.0),
}
"""Issue 14 §4's targets on 2 cores."""


def measure(scenario, repeats: int = 7) -> dict[str, Any]:
    import statistics

    from . import pipeline, runner

    pipeline.run_pure(scenario)  # warm-up: imports, caches (the same code then runs in the graph)
    vision_parts = vision_breakdown(scenario)
    pures, graph = [], {"single": [], "multi": []}
    with tempfile.TemporaryDirectory() as tmp:
        # interleaved rounds (pure, single, multi): this machine's speed drifts by up to 1.7x within minutes, and
        # each graph run divided by the pure run of its own round compares like with like
        for i in range(max(repeats, 1)):
            pures.append(pipeline.run_pure(scenario))
            for mode in graph:
                graph[mode].append(runner.run(scenario, mode=mode, bag_dir=f"{tmp}/{mode}{i}"))
        # the median pure run by wall time: one run on a shared machine can take twice as long
        pure = sorted(pures, key=lambda r: r.wall_time_s)[len(pures) // 2]
        out: dict[str, Any] = {
            "scenario": scenario.name, "seed": scenario.seed, "outcome": pure.outcome.value,
            "sim_time_s": pure.sim_time_s, "cycles": pure.cycles,
            "pure": {"wall_s": pure.wall_time_s, "rtf": pure.realtime_factor,
                     "per_cycle_ms": dict(pure.busy_per_cycle_ms_by_stage),
                     "wall_s_all": [r.wall_time_s for r in pures]},
            "vision_parts_ms_per_cycle": vision_parts,
        }
        for mode, done in graph.items():
            pair_ratios = [(g.loop_wall_s or float("nan")) / p.wall_time_s for g, p in zip(done, pures, strict=True)]
            # the median run by loop time: 2 cores shared by up to 6 processes make single figures noisy
            runs = sorted(done, key=lambda r: r.loop_wall_s or float("inf"))
            r = runs[len(runs) // 2]
            loop = r.loop_wall_s or float("nan")
            out[mode] = {
                "outcome": r.outcome.value, "wall_s": r.wall_time_s, "loop_wall_s": loop,
                "rtf_full_run": r.sim_time_s / r.wall_time_s, "rtf_loop": r.sim_time_s / loop,
                "loop_per_cycle_ms": 1e3 * loop / max(r.cycles or 1, 1),
                # the headline ratio: the median over the rounds of (graph loop ÷ that round's pure run)
                "graph_over_pure": statistics.median(pair_ratios),
                "graph_over_pure_each_round": [round(x, 3) for x in pair_ratios],
                "median_over_median": loop / pure.wall_time_s,
                "same_fuel_as_pure": r.fuel_used_kg == pure.fuel_used_kg,
                "repeats": repeats,
                "loop_wall_s_all": [x.loop_wall_s for x in done],
                "wall_s_all": sorted(x.wall_time_s for x in done),
            }
            if r.busy_per_cycle_ms_by_stage:
                out[mode]["busy_per_cycle_ms_by_node"] = r.busy_per_cycle_ms_by_stage
            if r.messaging_per_cycle_ms:
                out[mode]["messaging_per_cycle_ms"] = r.messaging_per_cycle_ms
        out["intra_process_ab"] = intra_process_ab(scenario, tmp)
        out["bag_writer_ab"] = bag_writer_ab(scenario, tmp)
    out["node_imports"] = node_import_times()
    from .campaign import throughput
    from .campaign.plan import DEFAULT_ENGINE

    out["campaign"] = throughput(runs=4, workers=2)
    # 8 runs: with 4, one slow start (a worker's first run) moves the rate by a quarter
    out["campaign_nominal"] = throughput(runs=8, workers=2, scenario="nominal", engine=DEFAULT_ENGINE)
    out["campaign_nominal_graph"] = throughput(runs=4, workers=2, scenario="nominal", engine="graph")
    head = headline(out)
    targets, bounds = judge(head, out)
    return {**head, "targets": targets, "bounded_by": bounds, **out}


def env_ab(scenario, tmp: str, var: str, a: tuple[str, str], b: tuple[str, str], pairs: int) -> dict[str, Any]:
    """The one-process graph with environment variable ``var`` set to ``a``'s value against ``b``'s (``(key, value)``
    each), runs interleaved in pairs (ABBA: the order alternates, so that the machine's drift hits both alike): the
    median loop time (s) of each, their ratio ``<b>_over_<a>`` and the ratio within each pair."""
    import os
    import statistics

    from . import runner

    loops: dict[str, list[float]] = {a[0]: [], b[0]: []}
    saved = os.environ.get(var)
    try:
        for i in range(pairs):
            for key, value in ((a, b) if i % 2 == 0 else (b, a)):
                os.environ[var] = value
                r = runner.run(scenario, mode="single", bag_dir=f"{tmp}/ab-{var}-{key}{i}")
                loops[key].append(r.loop_wall_s or float("nan"))
    finally:
        if saved is None:
            os.environ.pop(var, None)
        else:
            os.environ[var] = saved
    med_a, med_b = statistics.median(loops[a[0]]), statistics.median(loops[b[0]])
    return {f"{a[0]}_loop_s": med_a, f"{b[0]}_loop_s": med_b, f"{b[0]}_over_{a[0]}": med_b / med_a,
            f"{b[0]}_over_{a[0]}_each_pair": [round(y / x, 3) for x, y in zip(loops[a[0]], loops[b[0]], strict=True)],
            "pairs": pairs, "loops_s": loops}


def intra_process_ab(scenario, tmp: str, pairs: int = 3) -> dict[str, Any]:
    """Every message through DDS (``AVRD_INTRA_PROCESS=0``) against intra-process delivery (avrd_ros.intra_process)."""
    return env_ab(scenario, tmp, "AVRD_INTRA_PROCESS", ("dds", "0"), ("in_process", "1"), pairs)


def bag_writer_ab(scenario, tmp: str, pairs: int = 4) -> dict[str, Any]:
    """The bag written inline (``AVRD_BAG_WRITER=inline``) against the writer process (avrd_bringup.bag_writer)."""
    return env_ab(scenario, tmp, "AVRD_BAG_WRITER", ("inline", "inline"), ("process", "process"), pairs)


def node_import_times() -> dict[str, Any]:
    """What the multi run's start-up spends before any ROS work: wall time for fresh Python processes, started
    together as the runner starts the nodes, to do nothing (``bare_s``) and to import their node module (``all_s``),
    and each node module alone (s)."""
    import subprocess
    import sys

    from .runner import NODE_MODULES

    def together(codes: list[str]) -> float:
        t0 = time.perf_counter()
        procs = [subprocess.Popen([sys.executable, "-c", c]) for c in codes]
        for p in procs:
            p.wait()
        return time.perf_counter() - t0

    modules = {name: module for name, (module, _cls) in NODE_MODULES.items()}
    out: dict[str, Any] = {"bare_s": together(["pass"] * len(modules)),
                           "all_s": together([f"import {m}" for m in modules.values()])}
    out["each_s"] = {name: together([f"import {m}"]) for name, m in modules.items()}
    return out


def timed(fn, spent: dict[str, float], key: str):
    """``fn`` that adds the wall time (s) of each call to ``spent[key]`` (for breakdowns: here and
    tools/shell_breakdown.py)."""

    def wrapper(*a, **k):
        t0 = time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            spent[key] += time.perf_counter() - t0

    return wrapper


def vision_breakdown(scenario) -> dict[str, float]:
    """The pure vision stage's wall time per cycle (ms) split into ``camera`` (rendering the four frames),
    ``centroids``, ``interpretation`` (every solve of the cycle) and ``other`` (priors, covariances, the stage):
    one more pure run with timers around those calls (restored afterwards; the run itself is unchanged)."""
    from avrd_vision.core import measure as fsw
    from avrd_vision.core import sensor

    from . import pipeline

    spent = {"camera": 0.0, "centroids": 0.0, "interpretation": 0.0}
    saved = (sensor.CameraSensor.step, fsw.find_centroid, fsw.interpret, fsw.interpret_closed_form)
    sensor.CameraSensor.step = timed(saved[0], spent, "camera")  # type: ignore[method-assign]
    fsw.find_centroid = timed(saved[1], spent, "centroids")
    fsw.interpret = timed(saved[2], spent, "interpretation")
    fsw.interpret_closed_form = timed(saved[3], spent, "interpretation")
    try:
        r = pipeline.run_pure(scenario)
    finally:
        sensor.CameraSensor.step, fsw.find_centroid, fsw.interpret, fsw.interpret_closed_form = saved
    n = max(r.cycles or 1, 1)
    parts = {k: 1e3 * v / n for k, v in spent.items()}
    total = r.busy_per_cycle_ms_by_stage.get("vision", float("nan"))
    parts["other"] = total - sum(parts.values())
    parts["total"] = total
    return parts


def judge(h: dict[str, Any], m: dict[str, Any]) -> tuple[dict[str, Any], dict[str, str]]:
    """Each target of :data:`TARGETS` against this run's figures, and for each one missed what bounds it."""
    targets: dict[str, Any] = {}
    bounds: dict[str, str] = {}
    for name, (key, op, bound) in TARGETS.items():
        v = h.get(key)
        met = v is not None and (v >= bound if op == ">=" else v <= bound)
        targets[name] = {"figure": key, "target": f"{op} {bound:g}", "measured": v, "met": met}
        if not met:
            bounds[name] = _bound_text(name, h, m)
    return targets, bounds


def _f(v: Any, fmt: str = ".2f") -> str:
    return format(v, fmt) if isinstance(v, (int, float)) and math.isfinite(v) else "n/a"


def _bound_text(name: str, h: dict[str, Any], m: dict[str, Any]) -> str:
    """What bounds a missed target, in the figures of this measurement."""
    cycles = max(int(m.get("cycles") or 1), 1)
    pure = m.get("pure", {})
    pure_ms = 1e3 * float(pure.get("wall_s", float("nan"))) / cycles
    stages = ", ".join(f"{k} {_f(v)}" for k, v in (pure.get("per_cycle_ms") or {}).items())
    single, multi = m.get("single", {}), m.get("multi", {})
    if name == "single_rtf_full":
        loop_ms = single.get("loop_per_cycle_ms", float("nan"))
        return (f"the pure cores alone run at {_f(h.get('rtf_pure'), '.0f')}x ({_f(pure_ms)} ms/cycle: {stages}); "
                f"the graph adds {_f(loop_ms - pure_ms)} ms/cycle in the loop and {_f(h.get('startup_single_s'))} s "
                f"of start-up and shutdown (150x over {_f(m.get('sim_time_s'), '.0f')} s sim allows "
                f"{_f(float(m.get('sim_time_s') or 0) / 150.0)} s of wall time in all)")
    if name == "single_over_pure":
        loop_ms = single.get("loop_per_cycle_ms", float("nan"))
        busy = single.get("busy_per_cycle_ms_by_node") or {}
        in_nodes = sum(busy.values()) if busy else float("nan")
        msgs = single.get("messaging_per_cycle_ms") or {}
        build, record = msgs.get("build_serialise", float("nan")), msgs.get("record", float("nan"))
        allowed = (TARGETS["single_over_pure"][2] - 1.0) * pure_ms
        return (f"the graph's loop takes {_f(loop_ms)} ms/cycle against {_f(pure_ms)} ms for the pure cores: "
                f"{_f(in_nodes - pure_ms)} ms/cycle more inside the node callbacks (building and serialising the "
                f"messages {_f(build)}, rclpy's publish (and asking whether a DDS reader listens) "
                f"{_f(msgs.get('publish'))}, the recorder taking them (for the bag's writer process) {_f(record)}; "
                f"then converting, cycle gating) "
                f"and {_f(loop_ms - in_nodes)} ms/cycle outside them (the rclpy executor, the in-process deliveries, "
                f"the runner). The target leaves {_f(allowed)} ms/cycle of overhead; building, serialising and "
                f"recording the run's messages alone take {_f(build + record)}")
    if name == "multi_rtf_full":
        imports = m.get("node_imports") or {}
        return (f"start-up and shutdown take {_f(h.get('startup_multi_s'))} s of the {_f(multi.get('wall_s'))} s run "
                f"(a Python process per node, each importing rclpy, numpy, scipy and OpenCV, then DDS discovery, "
                f"on 2 cores: starting the node processes together and importing their modules alone takes "
                f"{_f(imports.get('all_s'))} s, {_f(imports.get('bare_s'))} s of it bare interpreter start-up); "
                f"the lockstep loop alone runs at {_f(h.get('rtf_multi_loop'), '.0f')}x, with every hop crossing a "
                f"process boundary")
    if name == "vision_ms_per_cycle":
        parts = m.get("vision_parts_ms_per_cycle") or {}
        return ("the pure vision stage per cycle (ms): " + ", ".join(f"{k} {_f(v)}" for k, v in parts.items())
                + " (four 640x480 frames rendered and centroided; P3P starts, MPROVE on each, and a second solve "
                  "with predicted motion compensation)")
    if name == "campaign_nominal_runs_per_min":
        c = m.get("campaign_nominal") or {}
        workers = int(c.get("workers") or 2)
        mean = c.get("mean_run_wall_s")
        ceiling = 60.0 * workers / mean if isinstance(mean, (int, float)) and mean > 0 else float("nan")
        p = m.get("campaign_nominal_graph") or {}
        return (f"a nominal {c.get('engine', 'graph')} run takes {_f(mean)} s of wall time in a worker ({workers} "
                f"workers on 2 cores): at most {_f(ceiling, '.1f')} runs/min with no campaign overhead at all; "
                f"with the graph engine {_f(p.get('runs_per_minute'), '.1f')} runs/min "
                f"({_f(p.get('mean_run_wall_s'))} s a run): the cores' own time per run bounds it")
    return "not measured"


def headline(m: dict[str, Any]) -> dict[str, Any]:
    """The :data:`HEADLINE` figures from a measurement (None where a figure could not be measured)."""

    def num(v: Any) -> float | None:
        return float(v) if isinstance(v, (int, float)) and math.isfinite(v) else None

    def outside_loop(r: dict[str, Any]) -> float | None:
        wall, loop = num(r.get("wall_s")), num(r.get("loop_wall_s"))
        return round(wall - loop, 3) if wall is not None and loop is not None else None

    single, multi = m["single"], m["multi"]
    return {
        "rtf_pure": num(m["pure"]["rtf"]),
        "rtf_single_full": num(single["rtf_full_run"]), "rtf_multi_full": num(multi["rtf_full_run"]),
        "rtf_single_loop": num(single["rtf_loop"]), "rtf_multi_loop": num(multi["rtf_loop"]),
        "graph_over_pure_single": num(single["graph_over_pure"]),
        "graph_over_pure_multi": num(multi["graph_over_pure"]),
        "startup_single_s": outside_loop(single), "startup_multi_s": outside_loop(multi),
        "campaign_runs_per_min": num((m.get("campaign") or {}).get("runs_per_minute")),
        "vision_pure_ms_per_cycle": num((m["pure"].get("per_cycle_ms") or {}).get("vision")),
        "campaign_nominal_runs_per_min": num((m.get("campaign_nominal") or {}).get("runs_per_minute")),
        "campaign_nominal_graph_runs_per_min": num((m.get("campaign_nominal_graph") or {}).get("runs_per_minute")),
    }


def _print_ab(ab: dict[str, Any] | None, what: str, a: str, b: str) -> None:
    """One line for an :func:`env_ab` result (keys named after its two settings ``a`` and ``b``)."""
    if not ab:
        return
    pairs = ab.get(f"{b}_over_{a}_each_pair")
    each = f" (each pair: {', '.join(_f(x) for x in pairs)})" if pairs else ""
    print(f"one process, {what} ({ab['pairs']} interleaved pairs): loop {_f(ab[f'{a}_loop_s'])} vs "
          f"{_f(ab[f'{b}_loop_s'])} s, ratio {_f(ab[f'{b}_over_{a}'])}{each}")


def print_table(m: dict[str, Any]) -> None:
    print(f"scenario {m['scenario']} seed {m['seed']}: {m['outcome']} after {m['sim_time_s']:.1f} s sim, "
          f"{m['cycles']} cycles")
    p = m["pure"]
    print(f"{'':14s}{'wall s':>9s}{'RTF full':>10s}{'loop s':>9s}{'RTF loop':>10s}{'ms/cycle':>10s}{'÷ pure':>8s}")
    print(f"{'pure cores':14s}{p['wall_s']:9.2f}{p['rtf']:10.1f}{p['wall_s']:9.2f}{p['rtf']:10.1f}"
          f"{1e3 * p['wall_s'] / m['cycles']:10.2f}{1.0:8.2f}")
    for mode in ("single", "multi"):
        r = m[mode]
        print(f"{'graph ' + mode:14s}{r['wall_s']:9.2f}{r['rtf_full_run']:10.1f}{r['loop_wall_s']:9.2f}"
              f"{r['rtf_loop']:10.1f}{r['loop_per_cycle_ms']:10.2f}{r['graph_over_pure']:8.2f}")
    print(f"graph rows: the median of {m['single']['repeats']} runs by loop time (loop s, all runs: single "
          f"{m['single']['loop_wall_s_all']}, multi {m['multi']['loop_wall_s_all']})")
    print("pure-core wall time per cycle by stage (ms): "
          + ", ".join(f"{k} {v:.2f}" for k, v in p["per_cycle_ms"].items()))
    busy = m["single"].get("busy_per_cycle_ms_by_node")
    if busy:
        print("graph (single) wall time per cycle inside each node's callbacks (ms): "
              + ", ".join(f"{k} {v:.2f}" for k, v in busy.items()))
    msgs = m["single"].get("messaging_per_cycle_ms")
    if msgs:
        print("  of which the messages (ms/cycle): " + ", ".join(f"{k} {_f(v)}" for k, v in msgs.items()))
    _print_ab(m.get("intra_process_ab"), "every message through DDS vs intra-process delivery", "dds", "in_process")
    _print_ab(m.get("bag_writer_ab"), "the bag written inline vs by the writer process", "inline", "process")
    print(f"outside the lockstep loop (start-up, discovery, shutdown): single {m['startup_single_s']} s, "
          f"multi {m['startup_multi_s']} s of {m['multi']['wall_s']:.2f} s")
    imports = m.get("node_imports")
    if imports:
        print(f"node processes started together: bare interpreters {_f(imports['bare_s'])} s, importing their "
              f"modules {_f(imports['all_s'])} s; each alone (s): "
              + ", ".join(f"{k} {_f(v)}" for k, v in imports["each_s"].items()))
    parts = m.get("vision_parts_ms_per_cycle")
    if parts:
        print("pure vision stage per cycle (ms): " + ", ".join(f"{k} {_f(v)}" for k, v in parts.items()))
    for key, label in (("campaign", "short_oracle runs"), ("campaign_nominal", "nominal runs"),
                       ("campaign_nominal_graph", "nominal runs")):
        c = m.get(key)
        if c:
            print(f"campaign throughput ({c.get('engine')} engine, {label}, 2 workers): "
                  + ", ".join(f"{k} {v:.2f}" if isinstance(v, float) else f"{k} {v}" for k, v in c.items()
                              if not isinstance(v, (dict, list))))
    for name, t in (m.get("targets") or {}).items():
        print(f"target {name}: {t['figure']} {t['target']}, measured {_f(t['measured'])}: "
              f"{'met' if t['met'] else 'NOT MET'}")
        if name in (m.get("bounded_by") or {}):
            print(f"  bounded by: {m['bounded_by'][name]}")

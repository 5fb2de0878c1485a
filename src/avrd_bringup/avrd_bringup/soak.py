"""``./avrd soak``: many runs back to back, in both modes, with random kills; then nothing may be left behind.

Each run is ``./avrd run --json`` in its own process (its own session, as from a terminal), single and multi mode
in turn, and suffers one random action at a random moment (``delay`` s after it started, start-up included):

* ``none`` — it runs to its end;
* ``node`` (multi mode) — one of its node processes is SIGKILLed: the run must end ``aborted`` naming it, its
  node logs kept in a directory named in the detail;
* ``runner`` — the runner itself is SIGKILLed: its nodes must die with it and free the domain;
* ``sigint``, ``sigterm``, ``sighup`` — the runner stops cleanly: ``aborted`` with the signal named in the detail,
  bag closed with its metadata (a signal that lands while Python is still starting, before the command runs,
  ends the process with nothing written: accepted, as long as nothing was written).

A kill that lands after the run has finished simply finds it done. Afterwards the soak checks, and reports:

* no process of the soak left (every process started carries ``AVRD_SOAK_TAG`` in its environment);
* no domain lock held by any of its runners (:func:`avrd_bringup.isolation.held_domains`);
* nothing left in the runs' ``$TMPDIR`` but the log directories that aborted runs named;
* every bag readable: the indexed reader for a closed bag, the streaming reader at least for the bag of a
  SIGKILLed runner (``bagread.stream_read``);
* every run that finished (reached an outcome) identical to the undisturbed ("solo") run of its seed, done
  first in single mode: same outcome, sim time, fuel and cycles, and the same chase truth track bit for bit.

Why a soak and not only unit tests: the failures it looks for (a node outliving its runner, a lease freed too
early, a scratch directory kept, a bag left unreadable) depend on *when* the kill lands; many random moments
find what a few fixed ones miss. The test suite runs a short soak (``test/reliability/test_soak.py``).
"""
from __future__ import annotations

import contextlib
import json
import os
import pathlib
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import uuid
from collections import Counter
from dataclasses import asdict, dataclass, field
from typing import Any

from avrd_common import topics as tp

ACTIONS = ("none", "node", "runner", "sigint", "sigterm", "sighup")
WEIGHTS = (3, 2, 2, 1, 1, 1)
TAG_VAR = "AVRD_SOAK_TAG"
RUN_TIMEOUT_S = 120.0
"""A run that has not ended this long after it started is a hang (killed, reported)."""
EXIT_GRACE_S = 10.0
"""How long a run's processes may take to disappear after its runner ended (PR_SET_PDEATHSIG is immediate)."""
NODE_MODULE_PREFIXES = ("avrd_sim.", "avrd_vision.", "avrd_estimation.", "avrd_guidance.")


@dataclass
class SoakRun:
    index: int
    mode: str
    seed: int
    action: str
    delay_s: float
    rc: int | None = None
    outcome: str | None = None
    detail: str = ""
    acted: bool = False  # the kill found the run still going
    bag: str = ""
    bag_messages: int | None = None
    bag_complete: bool | None = None
    identical_to_solo: bool | None = None  # for a run that reached an outcome
    problems: list[str] = field(default_factory=list)
    wall_s: float = 0.0


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "avrd_bringup.cli", *args]


def _tagged(tag: str) -> list[int]:
    """Pids of live processes whose environment carries the soak's tag (zombies excluded)."""
    import psutil

    pids = []
    for p in psutil.process_iter(["pid"]):
        try:
            if p.status() == psutil.STATUS_ZOMBIE:
                continue
            if p.environ().get(TAG_VAR) == tag:
                pids.append(p.pid)
        except (psutil.NoSuchProcess, psutil.AccessDenied, psutil.ZombieProcess):
            continue
    return pids


def _nodes_of(pid: int) -> list[int]:
    import psutil

    try:
        kids = psutil.Process(pid).children()
    except psutil.NoSuchProcess:
        return []
    out = []
    for k in kids:
        try:
            cmd = k.cmdline()
        except psutil.Error:
            continue
        if len(cmd) > 2 and cmd[1] == "-m" and cmd[2].startswith(NODE_MODULE_PREFIXES):
            out.append(k.pid)
    return out


def _truth_track(bag_dir: pathlib.Path):
    import numpy as np

    from .bagread import read_bag

    bag = read_bag(bag_dir, {tp.CHASE_TRUTH})
    return np.array([[m.position.x, m.position.y, m.position.z, m.velocity.x, m.velocity.y, m.velocity.z, m.mass]
                     for _, m in bag.get(tp.CHASE_TRUTH, [])])


def _last_json(text: str) -> dict[str, Any] | None:
    for line in reversed(text.strip().splitlines()):
        try:
            obj = json.loads(line)
        except ValueError:
            continue
        if isinstance(obj, dict):
            return obj
    return None


def _start(args: list[str], env: dict[str, str]) -> subprocess.Popen:
    return subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL,
                            text=True, start_new_session=True)


def _act(run: SoakRun, proc: subprocess.Popen, rng: random.Random) -> None:
    """Wait ``delay_s`` (or for the end of the run), then do the run's action if it is still going."""
    deadline = time.monotonic() + run.delay_s
    while time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    if proc.poll() is not None or run.action == "none":
        return
    if run.action == "node":
        nodes = _nodes_of(proc.pid)
        while not nodes and proc.poll() is None:  # not started yet: the first one up is the victim
            time.sleep(0.02)
            nodes = _nodes_of(proc.pid)
        if not nodes:
            return  # the run ended first: nothing to kill
        os.kill(rng.choice(nodes), signal.SIGKILL)
    else:
        sig = {"runner": signal.SIGKILL, "sigint": signal.SIGINT, "sigterm": signal.SIGTERM,
               "sighup": signal.SIGHUP}[run.action]
        os.kill(proc.pid, sig)
    run.acted = True


def _check_bag(run: SoakRun, bag: pathlib.Path) -> None:
    from .bagread import read_bag, stream_read

    if not bag.exists() or not list(bag.glob("*.mcap")):
        if run.outcome is not None:  # a run that reports an outcome has a bag
            run.problems.append("no bag")
        return
    try:
        streamed = stream_read(bag)
        run.bag_messages, run.bag_complete = int(streamed["messages"]), bool(streamed["complete"])
    except Exception as exc:
        run.problems.append(f"bag not readable by the streaming reader: {type(exc).__name__}: {exc}")
        return
    if run.rc is not None and run.rc >= 0:  # the runner closed its bag: it must be whole
        if not (bag / "metadata.yaml").exists():
            run.problems.append("bag closed without metadata.yaml")
        try:
            final = read_bag(bag, {tp.RUN_STATUS})[tp.RUN_STATUS][-1][1]
        except Exception as exc:
            run.problems.append(f"closed bag not readable: {type(exc).__name__}: {exc}")
            return
        if run.outcome and final.outcome != run.outcome:
            run.problems.append(f"bag's final status {final.outcome!r} is not the run's {run.outcome!r}")


def soak(runs: int = 50, seed: int = 0, out_dir: pathlib.Path | str | None = None, scenario: str = "short_oracle",
         seeds: tuple[int, ...] = (3, 4), progress=None) -> dict[str, Any]:
    """Run the soak (see the module docstring); the summary says what was done and every problem found."""
    from .isolation import held_domains

    rng = random.Random(seed)
    own_dir = out_dir is None
    base = pathlib.Path(out_dir) if out_dir is not None else pathlib.Path(tempfile.mkdtemp(prefix="avrd-soak-"))
    bags, tmp = base / "bags", base / "tmp"
    bags.mkdir(parents=True, exist_ok=True)
    tmp.mkdir(exist_ok=True)
    tag = uuid.uuid4().hex
    env = dict(os.environ, TMPDIR=str(tmp), **{TAG_VAR: tag})
    env.pop("AVRD_CALLER_CWD", None)
    started = time.monotonic()
    runner_pids: set[str] = set()

    solo: dict[int, dict[str, Any]] = {}
    for s in seeds:
        bag = bags / f"solo-seed{s}"
        p = subprocess.run(_cli("run", "--scenario", scenario, "--seed", str(s), "--bag", str(bag), "--json"),
                           env=env, capture_output=True, text=True, timeout=RUN_TIMEOUT_S)
        res = _last_json(p.stdout)
        if p.returncode != 0 or res is None or res.get("state") != "finished":
            raise RuntimeError(f"the solo run of seed {s} did not finish (exit {p.returncode}): "
                               f"{(p.stderr or p.stdout)[-500:]}")
        solo[s] = dict(res, track=_truth_track(bag))

    done: list[SoakRun] = []
    kept_logs: set[str] = set()
    for i in range(runs):
        mode = ("single", "multi")[i % 2]
        action = rng.choices(ACTIONS, WEIGHTS)[0]
        if action == "node" and mode == "single":  # one process: no node to kill apart from the runner
            action = rng.choice(("sigint", "sigterm", "sighup"))
        # a single run of the short scenario takes about 2.5 s, a multi one about 7 s (start-up included)
        run = SoakRun(index=i, mode=mode, seed=rng.choice(seeds), action=action,
                      delay_s=round(rng.uniform(0.3, 8.0 if mode == "multi" else 2.8), 2))
        bag = bags / f"run{i:03d}-{mode}-{action}"
        run.bag = str(bag)
        t0 = time.monotonic()
        proc = _start(_cli("run", "--scenario", scenario, "--seed", str(run.seed), "--mode", mode, "--bag", str(bag),
                           "--json"), env)
        runner_pids.add(str(proc.pid))
        _act(run, proc, rng)
        try:
            out, err = proc.communicate(timeout=max(1.0, RUN_TIMEOUT_S - (time.monotonic() - t0)))
        except subprocess.TimeoutExpired:
            proc.kill()
            out, err = proc.communicate()
            run.problems.append(f"hang: no end within {RUN_TIMEOUT_S:g} s")
        run.rc, run.wall_s = proc.returncode, round(time.monotonic() - t0, 2)
        res = _last_json(out)
        if res is not None:
            run.outcome, run.detail = res.get("outcome"), str(res.get("detail") or "")
            if res.get("node_logs"):
                kept_logs.add(str(res["node_logs"]))
        elif run.acted and not bag.exists() and (
                (run.rc == 1 and "avrd: interrupted" in err)  # stopped while loading the scenario
                or run.rc in (-signal.SIGINT, -signal.SIGTERM, -signal.SIGHUP)):  # or while Python was starting
            run.detail = "stopped before the run started (nothing written)"
        elif run.rc != -signal.SIGKILL:
            run.problems.append(f"no result (exit {run.rc}): {err.strip()[-300:]}")
        # the run's processes must be gone soon after its runner
        end = time.monotonic() + EXIT_GRACE_S
        alive = _tagged(tag)
        while alive and time.monotonic() < end:
            time.sleep(0.1)
            alive = _tagged(tag)
        if alive:
            run.problems.append(f"{len(alive)} process(es) outlived the run: {alive}")
            for pid in alive:
                with contextlib.suppress(OSError):
                    os.kill(pid, signal.SIGKILL)
        _check_bag(run, bag)
        _check_against_solo(run, res, solo.get(run.seed), bag)
        done.append(run)
        if progress:
            progress(run)

    leftovers = {"processes": _tagged(tag),
                 "locks": {d: pid for d, pid in held_domains().items() if pid in runner_pids},
                 "tmp": sorted(str(p) for p in tmp.iterdir() if str(p) not in kept_logs)}
    named_logs_exist = all(pathlib.Path(d).is_dir() for d in kept_logs)
    summary = {
        "runs": runs, "seed": seed, "scenario": scenario, "modes": dict(Counter(r.mode for r in done)),
        "actions": dict(Counter(r.action for r in done)),
        "acted": dict(Counter(r.action for r in done if r.acted)),
        "outcomes": dict(Counter(str(r.outcome) for r in done)),
        "finished": sum(1 for r in done if r.identical_to_solo is not None),
        "finished_identical_to_solo": sum(1 for r in done if r.identical_to_solo),
        "bags_complete": sum(1 for r in done if r.bag_complete),
        "bags_truncated_but_streamable": sum(1 for r in done if r.bag_complete is False and not r.problems),
        "kept_log_dirs": len(kept_logs), "kept_log_dirs_exist": named_logs_exist,
        "leftovers": leftovers, "problems": [f"run {r.index} ({r.mode}, {r.action}): {p}" for r in done
                                             for p in r.problems],
        "wall_time_s": round(time.monotonic() - started, 1), "dir": str(base),
        "runs_detail": [{k: v for k, v in asdict(r).items() if k != "problems"} for r in done],
    }
    if leftovers["processes"] or leftovers["locks"] or leftovers["tmp"]:
        summary["problems"].append(f"left behind: {json.dumps(leftovers)}")
    if not named_logs_exist:
        summary["problems"].append("a run named a log directory that does not exist")
    summary["ok"] = not summary["problems"]
    if own_dir and summary["ok"]:
        shutil.rmtree(base, ignore_errors=True)
        summary["dir"] = None
    return summary


def _check_against_solo(run: SoakRun, res: dict[str, Any] | None, ref: dict[str, Any] | None, bag) -> None:
    """A run that reached an outcome must be its seed's solo run exactly (figures and the truth track)."""
    import numpy as np

    if res is None or res.get("state") != "finished" or ref is None:
        return
    before = len(run.problems)
    for key in ("outcome", "sim_time_s", "fuel_used_kg", "cycles", "misalignment_deg"):
        if res.get(key) != ref.get(key):
            run.problems.append(f"{key} {res.get(key)!r} differs from the solo run's {ref.get(key)!r}")
    try:
        track = _truth_track(pathlib.Path(bag))
    except Exception as exc:
        run.problems.append(f"truth track not readable: {type(exc).__name__}: {exc}")
    else:
        if track.shape != ref["track"].shape or not np.array_equal(track, ref["track"]):
            run.problems.append("truth track differs from the solo run's")
    run.identical_to_solo = len(run.problems) == before


def print_summary(s: dict[str, Any], file=None) -> None:
    file = file or sys.stdout
    print(f"soak: {s['runs']} runs of {s['scenario']} ({s['modes']}), seed {s['seed']}, {s['wall_time_s']} s",
          file=file)
    print(f"  actions {s['actions']}; took effect {s['acted']}", file=file)
    print(f"  outcomes {s['outcomes']}; runs that finished: {s['finished']}, identical to their solo run: "
          f"{s['finished_identical_to_solo']}", file=file)
    print(f"  bags: {s['bags_complete']} complete, {s['bags_truncated_but_streamable']} cut by a SIGKILL and "
          f"readable by the streaming reader; node log directories kept (named in the detail): "
          f"{s['kept_log_dirs']}", file=file)
    lo = s["leftovers"]
    print(f"  left behind: {len(lo['processes'])} processes, {len(lo['locks'])} held domain locks, "
          f"{len(lo['tmp'])} temporary files or directories", file=file)
    for p in s["problems"]:
        print(f"  PROBLEM {p}", file=file)
    print("  ok" if s["ok"] else f"  FAILED (kept: {s['dir']})", file=file)

"""``./avrd campaign``: many dockings over a grid (profile × tumble axis × tumble rate × index), run on Dask.

The report's own results are Monte Carlo sets of DOCK runs over target tumble rates and axes (Phase 2 vs
Phase 3 systems, §III–IV); this module runs such a set and records it so another tool can tabulate it
(``avrd_bringup.report``). Every run is one task in a Dask worker process (a ``LocalCluster`` of
``processes=True, threads_per_worker=1`` by default, or an existing scheduler): it builds the scenario,
runs it (the ROS graph through :func:`avrd_bringup.runner.run`, or the pure cores through
:func:`avrd_bringup.pipeline.run_pure`), writes its per-cycle trajectory (:mod:`.trajectory`) and returns
one row. The driver appends each row to ``DIR/results.jsonl`` as it completes (flushed and fsynced), so a
crash loses at most the runs in flight; a restart with the same ``DIR`` skips every run_id already there.

Choices where nothing else decides:

* Seeds: ``derive_seed(campaign_seed, profile, axis, float(rate), index)`` — the rate is always a float, so
  ``1000`` and ``1000.0`` are the same cell. The row's ``replay`` is an ``./avrd run`` command line that
  rebuilds exactly that scenario (same overrides text, time limit included) in the graph's single mode.
* Axes: the named principal tumbles only (``yaw``, ``pitch``, ``roll``; a vector axis does not fit a
  comma-separated list). Profiles: the keys of ``avrd_common.profile.PROFILE_DEFAULTS``.
* Timeouts inside the task: a graph run is stopped cooperatively from the runner's ``on_status`` callback (the
  runner turns the exception into an ``aborted`` run and closes the bag); a silent node or a graph that never
  matches is already bounded by the runner's ``node_timeout_s``/``discovery_timeout_s``. A pure run gets a
  watchdog thread that raises :class:`RunTimeout` asynchronously in the task's thread. Both become
  ``status: "timeout"`` (outcome null, metrics of the partial run kept for graph runs). A task stuck in C
  code cannot be interrupted this way (not seen in practice).
* A truncated last line of ``results.jsonl`` (a crash mid-write) is cut off before appending, so the file
  stays one valid JSON object per line; complete lines are never rewritten. Other unreadable lines are
  ignored. A restart must use the same ``campaign_seed``, ``time_limit_s``, engine and scenario as the
  directory's ``campaign.json`` (otherwise its run_ids would mean other runs); the grid may grow.
* ``campaign.json`` is rewritten at each (re)start (``resumed``, ``skipped_runs``) and at the end.
* ``out_dir`` must be on a filesystem the workers share (trajectories are written by the workers).
* Rows carry three keys beyond the shared format: ``engine``, ``scenario`` and ``detail`` (the runner's
  reason for an aborted run).
"""
from __future__ import annotations

import contextlib
import ctypes
import datetime as dt
import gc
import json
import math
import os
import pathlib
import platform
import shlex
import shutil
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from avrd_common.profile import PROFILE_DEFAULTS
from avrd_common.seeds import derive_seed

from . import trajectory as tj

PROFILES: tuple[str, ...] = tuple(PROFILE_DEFAULTS)
AXES: tuple[str, ...] = ("yaw", "pitch", "roll")
ENGINES: tuple[str, ...] = ("graph", "pure")
OUTCOMES = ("docked", "crashed", "fuel_exhausted", "time_limit", "aborted")
RESULTS, CAMPAIGN, TRAJ_DIR, BAG_DIR = "results.jsonl", "campaign.json", "traj", "bags"
CONNECT_TIMEOUT_S = 5.0
ERROR_TAIL_CHARS = 2000


class RunTimeout(Exception):
    """A run exceeded ``run_timeout_s`` of wall time."""


class CampaignInputError(ValueError):
    """Bad campaign input, found before anything runs or is written; the message starts with the option."""


# --- the plan ------------------------------------------------------------------------------------------
def num_text(x: float) -> str:
    """Shortest positional text of a number that YAML reads back as the same value (``1000``, ``2.5``)."""
    return np.format_float_positional(float(x), trim="-")


def run_id(profile: str, axis: str, rate_deg_h: float, index: int) -> str:
    """``phase3-pitch-1000-003``: unique per cell and index, a valid file name."""
    return f"{profile}-{axis}-{num_text(rate_deg_h)}-{index:03d}"


@dataclass(frozen=True)
class RunSpec:
    """Everything a worker needs for one run (plain data: it is pickled to the worker)."""

    run_id: str
    profile: str
    axis: str
    rate_deg_h: float
    index: int
    seed: int
    scenario: str
    time_limit_s: float
    engine: str
    out_dir: str
    keep_bags: bool = False
    run_timeout_s: float = 300.0
    fail: bool = False

    def overrides(self) -> list[str]:
        return [f"target.tumble_axis={self.axis}", f"target.tumble_rate_deg_h={num_text(self.rate_deg_h)}",
                f"run.time_limit_s={num_text(self.time_limit_s)}"]

    def replay(self) -> str:
        """The ``./avrd run`` command that repeats this run (graph, single mode)."""
        parts = ["./avrd", "run"]
        if self.scenario != "nominal":
            parts += ["--scenario", self.scenario]
        parts += ["--profile", self.profile]
        for item in self.overrides():
            parts += ["--set", item]
        parts += ["--seed", str(self.seed)]
        return shlex.join(parts)


def plan(profiles: Sequence[str], rates: Sequence[float], axes: Sequence[str], runs: int, campaign_seed: int,
         *, scenario: str = "nominal", time_limit_s: float = 400.0, engine: str = "pure", out_dir: str = ".",
         keep_bags: bool = False, run_timeout_s: float = 300.0, fail_run_ids: Iterable[str] = ()) -> list[RunSpec]:
    """Every (profile, axis, rate, index) of the grid, in that nesting order (inputs already validated)."""
    fail = set(fail_run_ids)
    specs = []
    for profile in profiles:
        for axis in axes:
            for rate in rates:
                for index in range(runs):
                    rid = run_id(profile, axis, rate, index)
                    specs.append(RunSpec(
                        run_id=rid, profile=profile, axis=axis, rate_deg_h=float(rate), index=index,
                        seed=derive_seed(campaign_seed, profile, axis, float(rate), index), scenario=scenario,
                        time_limit_s=float(time_limit_s), engine=engine, out_dir=str(out_dir), keep_bags=keep_bags,
                        run_timeout_s=float(run_timeout_s), fail=rid in fail))
    return specs


# --- input checks (before anything runs or is written) ---------------------------------------------------
def _names(value: Sequence[str] | str, known: Sequence[str], option: str) -> list[str]:
    items = [s.strip() for s in value.split(",")] if isinstance(value, str) else list(value)
    if not items or any(not isinstance(s, str) or not s for s in items):
        raise CampaignInputError(f"{option}: give at least one of {', '.join(known)} (got {value!r})")
    unknown = [s for s in items if s not in known]
    if unknown:
        raise CampaignInputError(f"{option}: unknown {', '.join(map(repr, unknown))} (known: {', '.join(known)})")
    return list(dict.fromkeys(items))


def _rates(value: Sequence[float] | str) -> list[float]:
    items = [s.strip() for s in value.split(",")] if isinstance(value, str) else list(value)
    if not items:
        raise CampaignInputError("rates: the rate list is empty (give tumble rates in deg/h, e.g. 500,1000)")
    out = []
    for item in items:
        if isinstance(item, bool):
            raise CampaignInputError(f"rates: {item!r} is not a number")
        try:
            r = float(item)
        except (TypeError, ValueError):
            raise CampaignInputError(f"rates: {item!r} is not a number (tumble rates in deg/h)") from None
        if not math.isfinite(r) or r < 0.0:
            raise CampaignInputError(f"rates: {item!r} must be a finite rate >= 0 deg/h")
        out.append(r)
    return list(dict.fromkeys(out))


def _positive_int(value: Any, option: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise CampaignInputError(f"{option}: must be an integer >= 1, got {value!r}")
    return int(value)


def _positive_float(value: Any, option: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise CampaignInputError(f"{option}: must be a number, got {value!r}") from None
    if isinstance(value, bool) or not math.isfinite(x) or x <= 0.0:
        raise CampaignInputError(f"{option}: must be a finite number > 0, got {value!r}")
    return x


def _check_scenarios(specs: Sequence[RunSpec]) -> None:
    """Build each cell's scenario once, so a value the schema refuses stops the campaign before it starts."""
    from avrd_common.schema import ConfigError

    from . import scenario as scn

    seen = set()
    for s in specs:
        key = (s.profile, s.axis, s.rate_deg_h)
        if key in seen:
            continue
        seen.add(key)
        try:
            scn.load(s.scenario, s.overrides(), seed=s.seed, profile=s.profile)
        except ConfigError as exc:
            raise CampaignInputError(f"scenario: {exc}") from None


def _connect(scheduler: str, timeout: float = CONNECT_TIMEOUT_S):
    from distributed import Client

    if not isinstance(scheduler, str) or not scheduler.strip():
        raise CampaignInputError(f"scheduler: expected an address such as tcp://host:8786, got {scheduler!r}")
    try:
        return Client(scheduler, timeout=timeout, set_as_default=False)
    except Exception as exc:  # OSError, TimeoutError, ValueError (bad address) ...
        raise CampaignInputError(f"scheduler: cannot connect to {scheduler!r} within {timeout:g} s "
                         f"({type(exc).__name__}: {exc})") from None


# --- one run (executes in a worker process) --------------------------------------------------------------
class _Watchdog:
    """Raise :class:`RunTimeout` in the calling thread after ``seconds`` unless stopped first (pure engine)."""

    def __init__(self, seconds: float) -> None:
        self.tid = threading.get_ident()
        self.lock = threading.Lock()
        self.done = self.fired = False
        self.timer = threading.Timer(seconds, self._fire)
        self.timer.daemon = True

    def _fire(self) -> None:
        with self.lock:
            if not self.done:
                self.fired = True
                ctypes.pythonapi.PyThreadState_SetAsyncExc(ctypes.c_ulong(self.tid), ctypes.py_object(RunTimeout))

    def __enter__(self) -> _Watchdog:
        self.timer.start()
        return self

    def __exit__(self, *exc) -> None:
        self.timer.cancel()
        with self.lock:
            self.done = True
            if self.fired:  # clear an exception fired but not yet delivered
                ctypes.pythonapi.PyThreadState_SetAsyncExc(ctypes.c_ulong(self.tid), None)


def _clean(x: Any) -> float | None:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _rss_mb() -> float:
    import psutil

    return round(psutil.Process().memory_info().rss / 2**20, 2)


def _run_graph(spec: RunSpec, sc, meta: dict[str, Any]) -> tuple[dict[str, Any], dict | None, bool]:
    from . import runner

    out = pathlib.Path(spec.out_dir)
    if spec.keep_bags:
        bag_dir = out / BAG_DIR / spec.run_id
        if bag_dir.exists():  # left by an attempt that crashed before its row was written
            shutil.rmtree(bag_dir)
        scratch = None
    else:
        scratch = pathlib.Path(tempfile.mkdtemp(prefix=f"avrd-{spec.run_id}-"))
        bag_dir = scratch / "bag"
    started = time.monotonic()

    def watchdog(_status: dict[str, Any]) -> None:
        if time.monotonic() - started > spec.run_timeout_s:
            raise RunTimeout(f"exceeded run_timeout_s={spec.run_timeout_s:g}")

    try:
        result = runner.run(sc, mode="single", bag_dir=bag_dir, on_status=watchdog)
        timed_out = result.get("outcome") == "aborted" and str(result.get("detail", "")).startswith("RunTimeout")
        meta = dict(meta, outcome=result.get("outcome"))
        traj = tj.from_bag(bag_dir, meta) if (bag_dir / "metadata.yaml").exists() or any(bag_dir.glob("*.mcap")) \
            else None
        return result, traj, timed_out
    finally:
        if scratch is not None:
            shutil.rmtree(scratch, ignore_errors=True)


def _run_pure(spec: RunSpec, sc, meta: dict[str, Any]) -> tuple[dict[str, Any], dict | None, bool]:
    from . import pipeline

    try:
        with _Watchdog(spec.run_timeout_s):
            result = pipeline.run_pure(sc, record=True)
    except RunTimeout:
        return {"detail": f"RunTimeout: exceeded run_timeout_s={spec.run_timeout_s:g}"}, None, True
    history = result.pop("history")
    return result, tj.from_history(history, dict(meta, outcome=result.get("outcome"))), False


def execute(spec: RunSpec) -> dict[str, Any]:
    """Run one docking and return its results row (never raises: a failure is a row with its traceback)."""
    t0 = time.monotonic()
    row: dict[str, Any] = {
        "run_id": spec.run_id, "profile": spec.profile, "axis": spec.axis, "rate_deg_h": spec.rate_deg_h,
        "index": spec.index, "seed": spec.seed, "status": "ok", "error": "", "outcome": None,
        "sim_time_s": None, "fuel_used_kg": None, "misalignment_deg": None, "closing_speed_mps": None,
        "lateral_miss_m": None, "wall_time_s": None, "trajectory": None, "worker_pid": os.getpid(),
        "worker_rss_mb": None, "replay": spec.replay(), "engine": spec.engine, "scenario": spec.scenario,
        "detail": "",
    }
    try:
        from . import scenario as scn

        sc = scn.load(spec.scenario, spec.overrides(), seed=spec.seed, profile=spec.profile)
        if spec.fail:
            raise RuntimeError(f"forced failure of {spec.run_id} (fail_run_ids)")
        meta = {"outcome": None, "profile": spec.profile, "axis": spec.axis, "rate_deg_h": spec.rate_deg_h,
                "seed": spec.seed}
        run = _run_graph if spec.engine == "graph" else _run_pure
        result, traj, timed_out = run(spec, sc, meta)
        for key in ("sim_time_s", "fuel_used_kg", "misalignment_deg", "closing_speed_mps", "lateral_miss_m"):
            row[key] = _clean(result.get(key))
        row["detail"] = str(result.get("detail") or "")
        if timed_out:
            row.update(status="timeout", error=row["detail"])
        else:
            outcome = result.get("outcome")
            row["outcome"] = outcome if outcome in OUTCOMES else None
        if traj is not None:
            rel = f"{TRAJ_DIR}/{spec.run_id}.npz"
            tj.save(pathlib.Path(spec.out_dir) / rel, traj)
            row["trajectory"] = rel
    except Exception as exc:
        row.update(status="failed", outcome=None, error=_error_tail(exc))
    row["wall_time_s"] = round(time.monotonic() - t0, 3)
    gc.collect()
    row["worker_rss_mb"] = _rss_mb()
    return row


def _error_tail(exc: BaseException) -> str:
    text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    return text[-ERROR_TAIL_CHARS:]


def _failed_row(spec: RunSpec, exc: BaseException) -> dict[str, Any]:
    """Row for a task that never returned (its worker died, the scheduler gave up)."""
    return {"run_id": spec.run_id, "profile": spec.profile, "axis": spec.axis, "rate_deg_h": spec.rate_deg_h,
            "index": spec.index, "seed": spec.seed, "status": "failed", "error": _error_tail(exc), "outcome": None,
            "sim_time_s": None, "fuel_used_kg": None, "misalignment_deg": None, "closing_speed_mps": None,
            "lateral_miss_m": None, "wall_time_s": 0.0, "trajectory": None, "worker_pid": None,
            "worker_rss_mb": None, "replay": spec.replay(), "engine": spec.engine, "scenario": spec.scenario,
            "detail": ""}


# --- the results file --------------------------------------------------------------------------------
def read_results(path: pathlib.Path | str) -> list[dict[str, Any]]:
    """Rows of a results.jsonl, in file order; unreadable lines (a crash's truncated tail) are skipped."""
    path = pathlib.Path(path)
    if not path.is_file():
        return []
    rows = []
    for line in path.read_text(errors="replace").splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(row, dict) and isinstance(row.get("run_id"), str):
            rows.append(row)
    return rows


def repair_results(path: pathlib.Path) -> None:
    """Make the file end with a newline: cut an incomplete last line, or finish a complete one."""
    if not path.is_file() or path.stat().st_size == 0:
        return
    data = path.read_bytes()
    if data.endswith(b"\n"):
        return
    cut = data.rfind(b"\n") + 1
    try:
        json.loads(data[cut:])
        with open(path, "ab") as fh:
            fh.write(b"\n")
    except ValueError:
        with open(path, "r+b") as fh:
            fh.truncate(cut)


def _json_line(row: dict[str, Any]) -> str:
    return json.dumps(row, allow_nan=False, default=lambda o: o.item() if hasattr(o, "item") else str(o)) + "\n"


# --- memory --------------------------------------------------------------------------------------------
def memory_profile(rows: Iterable[dict[str, Any]], flat_mb_per_run: float = 1.0) -> dict[str, Any]:
    """Worker RSS over the runs each worker did (file order = its run order: one thread per worker).

    Per worker: runs, first/last/max RSS (MB), growth (last − first) and the least-squares slope in MB per
    run. The first run of a worker carries the imports and caches of the stages (tens of MB), so with 3 or
    more runs the slope leaves it out (``slope_mb_per_run`` measures a leak, not the warm-up). ``flat`` is
    True when no worker with 3 or more runs has a slope above ``flat_mb_per_run`` (None: too few runs).
    """
    series: dict[int, list[float]] = {}
    for r in rows:
        pid, rss = r.get("worker_pid"), _clean(r.get("worker_rss_mb"))
        if pid is not None and rss is not None:
            series.setdefault(int(pid), []).append(rss)
    workers = {}
    for pid, rss in series.items():
        y = np.asarray(rss)
        steady = y[1:] if len(y) >= 3 else y
        slope = float(np.polyfit(np.arange(len(steady)), steady, 1)[0]) if len(steady) >= 2 else 0.0
        workers[str(pid)] = {"runs": len(y), "first_mb": float(y[0]), "last_mb": float(y[-1]),
                             "max_mb": float(y.max()), "growth_mb": float(y[-1] - y[0]), "slope_mb_per_run": slope}
    judged = [w for w in workers.values() if w["runs"] >= 3]
    return {
        "workers": workers,
        "max_growth_mb": max((w["growth_mb"] for w in workers.values()), default=0.0),
        "max_slope_mb_per_run": max((w["slope_mb_per_run"] for w in workers.values()), default=0.0),
        "flat": all(w["slope_mb_per_run"] <= flat_mb_per_run for w in judged) if judged else None,
        "flat_threshold_mb_per_run": flat_mb_per_run,
    }


# --- summary -------------------------------------------------------------------------------------------
def cell_summary(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """Docked / total (and failures) per (profile, axis, rate) cell, in first-seen order."""
    cells: dict[tuple, dict[str, Any]] = {}
    for r in rows:
        key = (r["profile"], r["axis"], float(r["rate_deg_h"]))
        c = cells.setdefault(key, {"profile": key[0], "axis": key[1], "rate_deg_h": key[2], "total": 0,
                                   "docked": 0, "failed": 0, "timeout": 0})
        c["total"] += 1
        c["docked"] += r.get("outcome") == "docked"
        c["failed"] += r.get("status") == "failed"
        c["timeout"] += r.get("status") == "timeout"
    return list(cells.values())


def print_summary(result: dict[str, Any], file=None) -> None:
    file = file or sys.stdout
    print(f"campaign {result['out_dir']}: {result['total']} runs ({result['ran']} run now, {result['skipped']} "
          f"already done), {result['docked']} docked, wall {result['wall_time_s']:.1f} s", file=file)
    print(f"{'profile':8s} {'axis':6s} {'rate deg/h':>10s} {'docked/total':>13s} {'failed':>7s} {'timeout':>8s}",
          file=file)
    for c in result["cells"]:
        print(f"{c['profile']:8s} {c['axis']:6s} {num_text(c['rate_deg_h']):>10s} "
              f"{c['docked']:>6d}/{c['total']:<6d} {c['failed']:>7d} {c['timeout']:>8d}", file=file)
    mem = result.get("memory", {})
    if mem.get("workers"):
        print(f"worker RSS: max growth {mem['max_growth_mb']:.1f} MB, max slope {mem['max_slope_mb_per_run']:.2f} "
              f"MB/run (flat: {mem['flat']})", file=file)


# --- the campaign ----------------------------------------------------------------------------------------
def _machine() -> dict[str, Any]:
    import psutil

    return {"cores": os.cpu_count(), "memory_gb": round(psutil.virtual_memory().total / 1e9, 2),
            "python": platform.python_version(), "platform": platform.platform()}


def _command(profiles, rates, axes, runs, workers, scheduler, out_dir, seed, time_limit_s, engine, keep_bags,
             scenario) -> str:
    parts = ["./avrd", "campaign", "--profiles", ",".join(profiles), "--rates", ",".join(map(num_text, rates)),
             "--axes", ",".join(axes), "--runs", str(runs), "--workers", str(workers)]
    if scheduler:
        parts += ["--scheduler", scheduler]
    parts += ["--out", str(out_dir), "--seed", str(seed), "--time-limit", num_text(time_limit_s), "--engine", engine]
    if keep_bags:
        parts.append("--keep-bags")
    if scenario != "nominal":
        parts += ["--scenario", scenario]
    return shlex.join(parts)


def _now() -> str:
    return dt.datetime.now(dt.UTC).astimezone().isoformat(timespec="seconds")


def _write_json(path: pathlib.Path, data: dict[str, Any]) -> None:
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(data, indent=2) + "\n")
    os.replace(tmp, path)


def _check_same_campaign(path: pathlib.Path, want: dict[str, Any]) -> None:
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError):
        return  # unreadable: it is rewritten below
    for key, value in want.items():
        if key in old and old[key] != value:
            raise CampaignInputError(f"out_dir: {path.parent} holds a campaign with {key}={old[key]!r} "
                                     f"(this one: {value!r}); use a new directory")


class _ProgressBar:
    """Runs done / total, docked so far, elapsed and ETA, on stderr (rich)."""

    def __init__(self, total: int, done: int, docked: int, enabled: bool) -> None:
        self.docked, self.p = docked, None
        if not enabled:
            return
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self.p = Progress(TextColumn("[bold]campaign[/]"), BarColumn(), MofNCompleteColumn(),
                          TextColumn("docked {task.fields[docked]}"), TimeElapsedColumn(),
                          TextColumn("ETA"), TimeRemainingColumn(), console=Console(stderr=True))
        self.task = self.p.add_task("runs", total=total, completed=done, docked=docked)
        self.p.start()

    def advance(self, row: dict[str, Any]) -> None:
        self.docked += row.get("outcome") == "docked"
        if self.p is not None:
            self.p.update(self.task, advance=1, docked=self.docked)

    def close(self) -> None:
        if self.p is not None:
            self.p.stop()


def run_campaign(
    profiles: Sequence[str] | str,
    rates: Sequence[float] | str,
    axes: Sequence[str] | str,
    runs: int,
    out_dir: pathlib.Path | str,
    workers: int = 2,
    scheduler: str | None = None,
    campaign_seed: int = 0,
    time_limit_s: float = 400.0,
    engine: str = "graph",
    keep_bags: bool = False,
    progress: bool = True,
    run_timeout_s: float = 300.0,
    fail_run_ids: Iterable[str] = (),
    scenario: str = "nominal",
) -> dict[str, Any]:
    """Run every (profile, axis, rate, index) not yet in ``out_dir/results.jsonl``; return the summary.

    Raises ValueError naming the option, before anything runs or is written, for bad input (unknown profile,
    axis or engine; empty, negative or non-numeric rates; runs or workers < 1; an unreachable scheduler).
    """
    profiles = _names(profiles, PROFILES, "profiles")
    axes = _names(axes, AXES, "axes")
    rates = _rates(rates)
    runs = _positive_int(runs, "runs")
    workers = _positive_int(workers, "workers")
    if engine not in ENGINES:
        raise CampaignInputError(f"engine: must be one of {', '.join(ENGINES)}, got {engine!r}")
    time_limit_s = _positive_float(time_limit_s, "time_limit_s")
    run_timeout_s = _positive_float(run_timeout_s, "run_timeout_s")
    if isinstance(campaign_seed, bool) or not isinstance(campaign_seed, (int, np.integer)) or campaign_seed < 0:
        raise CampaignInputError(f"campaign_seed: must be an integer >= 0, got {campaign_seed!r}")
    if isinstance(fail_run_ids, str):
        fail_run_ids = [fail_run_ids]
    out = pathlib.Path(out_dir).resolve()
    if out.exists() and not out.is_dir():
        raise CampaignInputError(f"out_dir: {out} exists and is not a directory")
    specs = plan(profiles, rates, axes, runs, int(campaign_seed), scenario=scenario, time_limit_s=time_limit_s,
                 engine=engine, out_dir=str(out), keep_bags=keep_bags, run_timeout_s=run_timeout_s,
                 fail_run_ids=fail_run_ids)
    _check_scenarios(specs)
    identity = {"campaign_seed": int(campaign_seed), "time_limit_s": time_limit_s, "engine": engine,
                "scenario": scenario}
    if (out / CAMPAIGN).is_file():
        _check_same_campaign(out / CAMPAIGN, identity)
    client = _connect(scheduler) if scheduler else None  # unreachable: ValueError before anything is written

    started_wall, started = time.monotonic(), _now()
    out.mkdir(parents=True, exist_ok=True)
    results = out / RESULTS
    repair_results(results)
    previous = {r["run_id"]: r for r in read_results(results)}
    todo = [s for s in specs if s.run_id not in previous]
    done_rows = [previous[s.run_id] for s in specs if s.run_id in previous]
    meta = {"profiles": profiles, "rates": rates, "axes": axes, "runs": runs, "campaign_seed": int(campaign_seed),
            "workers": workers, "scheduler": scheduler, "started": started, "finished": None, "wall_time_s": None,
            "machine": _machine(), "time_limit_s": time_limit_s,
            "command": _command(profiles, rates, axes, runs, workers, scheduler, out, campaign_seed, time_limit_s,
                                engine, keep_bags, scenario),
            "engine": engine, "scenario": scenario, "run_timeout_s": run_timeout_s, "keep_bags": keep_bags,
            "resumed": bool(previous), "skipped_runs": len(done_rows), "total_runs": len(specs)}
    _write_json(out / CAMPAIGN, meta)

    new_rows: list[dict[str, Any]] = []
    bar = _ProgressBar(len(specs), len(done_rows), sum(r.get("outcome") == "docked" for r in done_rows), progress)
    cluster = None
    runs_started = runs_finished = None
    try:
        if todo:
            if client is None:
                cluster, client = _local_cluster(workers)
            runs_started = time.monotonic()
            new_rows = _execute_all(client, todo, results, bar)
            runs_finished = time.monotonic()
    finally:
        bar.close()
        if cluster is not None:
            with contextlib.suppress(Exception):
                client.close()
            with contextlib.suppress(Exception):
                cluster.close()
        elif client is not None:
            with contextlib.suppress(Exception):
                client.close()
    wall = round(time.monotonic() - started_wall, 3)
    meta.update(finished=_now(), wall_time_s=wall)
    _write_json(out / CAMPAIGN, meta)

    order = {s.run_id: i for i, s in enumerate(specs)}
    rows = sorted(done_rows + new_rows, key=lambda r: order.get(r["run_id"], len(order)))
    by_status = {k: sum(r.get("status") == k for r in rows) for k in ("ok", "failed", "timeout")}
    return {
        "out_dir": str(out), "results": str(results), "total": len(specs), "ran": len(new_rows),
        "skipped": len(done_rows), "docked": sum(r.get("outcome") == "docked" for r in rows), "status": by_status,
        "cells": cell_summary(rows), "memory": memory_profile(read_results(results)), "wall_time_s": wall,
        "runs_wall_s": round(runs_finished - runs_started, 3) if runs_started and runs_finished else 0.0,
        "workers": workers, "engine": engine,
    }


def _local_cluster(workers: int):
    import logging

    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR)
    return cluster, Client(cluster, set_as_default=False)


def _execute_all(client, todo: Sequence[RunSpec], results: pathlib.Path, bar: _ProgressBar) -> list[dict[str, Any]]:
    """Submit every run, append each row as it completes (flushed and fsynced), return the new rows."""
    from distributed import as_completed

    stamp = f"{os.getpid()}-{time.time_ns()}"
    futures = {client.submit(execute, spec, key=f"avrd-run-{spec.run_id}-{stamp}", pure=False): spec
               for spec in todo}
    rows = []
    with open(results, "a", encoding="utf-8") as fh:
        for fut in as_completed(list(futures), loop=client.loop):
            spec = futures[fut]
            try:
                row = fut.result()
            except Exception as exc:  # the worker died or the task could not be run
                row = _failed_row(spec, exc)
            fh.write(_json_line(row))
            fh.flush()
            os.fsync(fh.fileno())
            rows.append(row)
            bar.advance(row)
            fut.release()
    return rows


# --- bench and CLI -----------------------------------------------------------------------------------------
def throughput(runs: int = 4, workers: int = 2, engine: str = "graph") -> dict[str, Any]:
    """Runs per minute per worker: a tiny campaign of ``short_oracle`` (start-up excluded from the rate)."""
    with tempfile.TemporaryDirectory(prefix="avrd-throughput-") as tmp:
        r = run_campaign(["phase3"], [0.0], ["pitch"], runs, tmp, workers=workers, time_limit_s=200.0,
                         engine=engine, progress=False, scenario="short_oracle")
        rows = read_results(pathlib.Path(tmp) / RESULTS)
    minutes = r["runs_wall_s"] / 60.0
    per_min = runs / minutes if minutes > 0 else None
    walls = [x["wall_time_s"] for x in rows if x.get("wall_time_s") is not None]
    return {"runs": runs, "workers": workers, "engine": engine, "scenario": "short_oracle",
            "docked": r["docked"], "failed": r["status"]["failed"], "campaign_wall_s": r["wall_time_s"],
            "runs_wall_s": r["runs_wall_s"], "runs_per_minute": per_min,
            "runs_per_minute_per_worker": per_min / workers if per_min else None,
            "mean_run_wall_s": float(np.mean(walls)) if walls else None}


def add_arguments(p) -> None:
    """The ``./avrd campaign`` options (for cli.build_parser: ``campaign.add_arguments(p)``)."""
    p.add_argument("--profiles", default="phase2,phase3", help="comma-separated: phase3,phase2")
    p.add_argument("--rates", default="500,1000,2000,3000,4000", help="comma-separated tumble rates, deg/h")
    p.add_argument("--axes", default="pitch,yaw", help="comma-separated tumble axes: yaw,pitch,roll")
    p.add_argument("--runs", type=int, default=10, help="runs per cell (profile × axis × rate)")
    p.add_argument("--workers", type=int, default=2, help="Dask worker processes of the local cluster")
    p.add_argument("--scheduler", default=None, help="address of a running Dask scheduler (default: local cluster)")
    p.add_argument("--out", default=None, help="campaign directory (default campaigns/<time>); rerun to resume")
    p.add_argument("--seed", type=int, default=0, help="campaign seed (each run's seed is derived from it)")
    p.add_argument("--time-limit", dest="time_limit", type=float, default=400.0, help="sim time limit per run, s")
    p.add_argument("--engine", choices=ENGINES, default="graph", help="graph: ROS graph per run; pure: no ROS")
    p.add_argument("--keep-bags", dest="keep_bags", action="store_true", help="keep each run's bag in DIR/bags")
    p.add_argument("--run-timeout", dest="run_timeout", type=float, default=300.0, help="wall s per run")
    p.add_argument("--json", action="store_true", help="print one JSON object on the last line")


def main(args) -> int:
    """``./avrd campaign``: 0 done (whatever the outcomes), 2 bad input (nothing started)."""
    out = getattr(args, "out", None) or pathlib.Path("campaigns") / dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    try:
        result = run_campaign(
            args.profiles, args.rates, args.axes, args.runs, out, workers=args.workers,
            scheduler=getattr(args, "scheduler", None), campaign_seed=getattr(args, "seed", 0) or 0,
            time_limit_s=getattr(args, "time_limit", 400.0), engine=getattr(args, "engine", "graph"),
            keep_bags=bool(getattr(args, "keep_bags", False)),
            run_timeout_s=getattr(args, "run_timeout", None) or 300.0,
            progress=not getattr(args, "no_progress", False))
    except CampaignInputError as exc:
        print(f"avrd: bad input: {exc}", file=sys.stderr)
        return 2
    result["report"] = _build_report(result["out_dir"])
    print_summary(result, file=sys.stderr if args.json else sys.stdout)
    if args.json:
        print(json.dumps(result, default=str))
    return 0


def _build_report(out_dir: str) -> str | None:
    """Call ``avrd_bringup.report.build_report(out_dir)`` when that module exists; its failure is reported."""
    try:
        from .report import build_report
    except ImportError:
        return None
    try:
        r = build_report(out_dir)
        return str(r) if r is not None else "built"
    except Exception as exc:  # the campaign's results stay valid whatever the report does
        print(f"avrd: report failed: {type(exc).__name__}: {exc}", file=sys.stderr)
        return f"failed: {type(exc).__name__}: {exc}"


__all__ = ["AXES", "ENGINES", "PROFILES", "RunSpec", "RunTimeout", "add_arguments", "cell_summary", "execute",
           "main", "memory_profile", "plan", "read_results", "repair_results", "run_campaign", "run_id",
           "throughput"]

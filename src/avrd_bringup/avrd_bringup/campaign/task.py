"""One run of a campaign, inside a Dask worker: scenario, docking, trajectory file, one results row.

:func:`execute` builds the scenario, runs it (the ROS graph through :func:`avrd_bringup.runner.run`, or the
pure cores through :func:`avrd_bringup.pipeline.run_pure`; both return a
:class:`avrd_bringup.results.RunResult`), writes its per-cycle trajectory (:mod:`avrd_bringup.trajectory`)
and returns one row. It never raises: a failure is a row with its traceback.

Choices where nothing else decides:

* Timeouts inside the task: a graph run is stopped cooperatively from the runner's ``on_status`` callback (the
  runner turns the exception into an ``aborted`` run and closes the bag); a silent node or a graph that never
  matches is already bounded by the runner's ``node_timeout_s``/``discovery_timeout_s``. A pure run gets a
  watchdog thread that raises :class:`RunTimeout` asynchronously in the task's thread. Both become
  ``status: "timeout"`` (outcome null, metrics of the partial run kept for graph runs). A task stuck in C
  code cannot be interrupted this way (not seen in practice).
* ``out_dir`` must be on a filesystem the workers share (trajectories are written by the workers).
* Without ``keep_bags`` a graph run's bag goes to a scratch directory (``$TMPDIR/avrd-<run_id>-*``) that is
  removed once the trajectory is extracted; when the run fails there (the bag cannot be read, the extraction
  raises), the directory is kept and named in the row's error, since the bag is then the evidence.
* Rows carry four keys beyond the shared format: ``engine``, ``scenario``, ``detail`` (the runner's
  reason for an aborted run) and ``faults`` (the ``--faults`` items injected, ``KEY=VALUE``). The outcome is the
  plain string of an :class:`avrd_common.outcomes.Outcome`.
"""
from __future__ import annotations

import ctypes
import gc
import os
import pathlib
import shutil
import tempfile
import threading
import time
import traceback
from typing import Any

import numpy as np

from avrd_common.outcomes import Outcome

from .. import trajectory as tj
from ..results import RunResult
from .plan import RunSpec
from .store import _clean

TRAJ_DIR, BAG_DIR = "traj", "bags"
ERROR_TAIL_CHARS = 2000
METRICS = ("sim_time_s", "fuel_used_kg", "misalignment_deg", "closing_speed_mps", "lateral_miss_m")
"""The RunResult figures copied into a row."""


class RunTimeout(Exception):
    """A run exceeded ``run_timeout_s`` of wall time."""


class ScratchKept(RuntimeError):
    """A graph run failed after writing its bag to scratch; the message names the directory kept."""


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


def warm_worker(engine: str) -> bool:
    """Import, once per worker process, what a run of ``engine`` imports (the pure cores with numpy, scipy and OpenCV;
    for the graph also rclpy, the messages, the runner, the recorder and every node module), so the first run of a
    worker costs what the others cost (run with ``client.run`` before the runs are submitted). Never raises."""
    import importlib

    try:
        from .. import assembly, pipeline  # noqa: F401  (the pure cores, their numpy/scipy/OpenCV)

        if engine == "graph":
            from .. import recorder, runner  # noqa: F401

            for module, _cls in runner.NODE_MODULES.values():
                importlib.import_module(module)
    except Exception:  # a broken import shows in the run's own row, with its traceback
        return False
    return True


def _rss_mb() -> float:
    import psutil

    return round(psutil.Process().memory_info().rss / 2**20, 2)


def _outcome_text(outcome: Any) -> str | None:
    """The plain string of an outcome, None when it is not one of :class:`Outcome`."""
    o = Outcome.parse(outcome)
    return None if o is None else o.value


def _run_graph(spec: RunSpec, sc, meta: dict[str, Any]) -> tuple[RunResult, dict | None, bool]:
    from .. import runner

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
        # the bag written inline: the campaign's workers keep every core busy already, and a writer process per run
        # would add its start-up (~0.2 s of CPU) to each run
        result = runner.run(sc, mode="single", bag_dir=bag_dir, on_status=watchdog, inline_bag=True)
        timed_out = result.outcome == Outcome.ABORTED and str(result.detail or "").startswith("RunTimeout")
        meta = dict(meta, outcome=_outcome_text(result.outcome))
        traj = tj.from_bag(bag_dir, meta) if (bag_dir / "metadata.yaml").exists() or any(bag_dir.glob("*.mcap")) \
            else None
    except BaseException as exc:
        if scratch is not None and bag_dir.exists() and isinstance(exc, Exception):  # keep the evidence, say where
            raise ScratchKept(f"{type(exc).__name__}: {exc} (bag kept in {scratch})") from exc
        if scratch is not None:
            shutil.rmtree(scratch, ignore_errors=True)
        raise
    if scratch is not None:
        shutil.rmtree(scratch, ignore_errors=True)
    return result, traj, timed_out


def _run_pure(spec: RunSpec, sc, meta: dict[str, Any]) -> tuple[RunResult, dict | None, bool]:
    from .. import pipeline

    try:
        with _Watchdog(spec.run_timeout_s):
            result = pipeline.run_pure(sc, record=True)
    except RunTimeout:
        return RunResult(state="aborted", outcome=Outcome.ABORTED,
                         detail=f"RunTimeout: exceeded run_timeout_s={spec.run_timeout_s:g}"), None, True
    history, result.history = result.history, None  # the row does not need it once the trajectory is made
    return result, tj.from_history(history, dict(meta, outcome=_outcome_text(result.outcome))), False


def execute(spec: RunSpec) -> dict[str, Any]:
    """Run one docking and return its results row (never raises: a failure is a row with its traceback)."""
    t0 = time.monotonic()
    row: dict[str, Any] = {
        "run_id": spec.run_id, "profile": spec.profile, "axis": spec.axis, "rate_deg_h": spec.rate_deg_h,
        "index": spec.index, "seed": spec.seed, "status": "ok", "error": "", "outcome": None,
        "sim_time_s": None, "fuel_used_kg": None, "misalignment_deg": None, "closing_speed_mps": None,
        "lateral_miss_m": None, "wall_time_s": None, "trajectory": None, "worker_pid": os.getpid(),
        "worker_rss_mb": None, "replay": spec.replay(), "engine": spec.engine, "scenario": spec.scenario,
        "detail": "", "faults": [f.removeprefix("faults.") for f in spec.faults], "phase_deg": spec.phase_deg,
        "sets": list(spec.sets),
    }
    try:
        from .. import scenario as scn

        sc = scn.load(spec.scenario, spec.overrides(), seed=spec.seed, profile=spec.base_profile)
        if spec.fail:
            raise RuntimeError(f"forced failure of {spec.run_id} (fail_run_ids)")
        meta = {"outcome": None, "profile": spec.profile, "axis": spec.axis, "rate_deg_h": spec.rate_deg_h,
                "seed": spec.seed}
        run = _run_graph if spec.engine == "graph" else _run_pure
        result, traj, timed_out = run(spec, sc, meta)
        for key in METRICS:
            row[key] = _clean(getattr(result, key))
        row["detail"] = str(result.detail or "")
        if timed_out:
            row.update(status="timeout", error=row["detail"])
        else:
            row["outcome"] = _outcome_text(result.outcome)
        if traj is not None:
            row.update(traj_figures(traj))
            rel = f"{TRAJ_DIR}/{spec.run_id}.npz"
            tj.save(pathlib.Path(spec.out_dir) / rel, traj)
            row["trajectory"] = rel
    except Exception as exc:
        row.update(status="failed", outcome=None, error=_error_tail(exc))
    row["wall_time_s"] = round(time.monotonic() - t0, 3)
    gc.collect()
    row["worker_rss_mb"] = _rss_mb()
    return row


def traj_figures(traj: dict[str, Any]) -> dict[str, float]:
    """The per-run figures the report shows by rate, from the trajectory: fuel commanded for translation and for
    attitude (the guidance's split), time without a valid measurement (total and longest stretch)."""
    hidden, longest = tj.time_hidden(traj)
    return {"fuel_translation_kg": round(float(np.sum(traj["fuel_translation"])), 4),
            "fuel_attitude_kg": round(float(np.sum(traj["fuel_attitude"])), 4),
            "time_hidden_s": round(hidden, 3), "time_hidden_max_s": round(longest, 3)}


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
            "detail": "", "faults": [f.removeprefix("faults.") for f in spec.faults], "phase_deg": spec.phase_deg,
        "sets": list(spec.sets)}

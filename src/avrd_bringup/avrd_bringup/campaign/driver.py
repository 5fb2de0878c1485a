"""The campaign driver: check the input, plan, run every missing run on Dask, append each row as it completes.

Every run is one task in a Dask worker process (a ``LocalCluster`` of ``processes=True, threads_per_worker=1``
by default, or an existing scheduler) running :func:`avrd_bringup.campaign.task.execute`. The driver appends
each row to ``DIR/results.jsonl`` as it completes (flushed and fsynced), so a crash loses at most the runs in
flight; a restart with the same ``DIR`` skips every run_id already there (:mod:`.store`). A progress bar on
stderr shows runs done, docked so far and the ETA. :func:`throughput` is the ``./avrd bench`` figure of a tiny
campaign.

Interruption and clean-up (issue 12): the local cluster's processes are started with SIGINT ignored, so a Ctrl-C in
the terminal (which signals the whole process group) reaches only the driver, which stops submitting, closes the
cluster and lets :class:`KeyboardInterrupt` go to the CLI (one line, no traceback; the rows already written stay,
a rerun resumes). The cluster's scratch space (``dask-scratch-space``) lives in a temporary directory removed when
the cluster closes. A ``--scheduler`` address is checked for its form and probed with a plain TCP connection
(:data:`PROBE_TIMEOUT_S`) before Dask is asked to connect, so a refused or unreachable address fails in about a
second with one message instead of Dask's 10 s retry and traceback.
"""
from __future__ import annotations

import contextlib
import datetime as dt
import os
import pathlib
import platform
import shlex
import signal
import socket
import tempfile
import threading
import time
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from avrd_common.outcomes import Outcome

from .plan import (
    AXES,
    ENGINES,
    PHASES,
    PROFILES,
    CampaignInputError,
    RunSpec,
    _check_scenarios,
    _positive_float,
    _positive_int,
    num_text,
    parse_faults,
    parse_names,
    parse_rates,
    parse_sets,
    plan,
)
from .store import CAMPAIGN, RESULTS, _check_same_campaign, _json_line, _write_json, read_results, repair_results
from .summary import cell_summary, memory_profile
from .task import _failed_row, execute, warm_worker

CONNECT_TIMEOUT_S = 5.0
PROBE_TIMEOUT_S = 2.0
SCHEMES = ("tcp", "tls")


def _scheduler_address(scheduler: Any) -> tuple[str, int]:
    """``(host, port)`` of a ``tcp://host:port`` (or ``tls://``) address, or CampaignInputError saying why not."""
    example = "expected an address such as tcp://127.0.0.1:8786"
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise CampaignInputError(f"scheduler: {example}, got {scheduler!r}")
    text = scheduler.strip()
    shown = text if len(text) <= 80 else text[:77] + "..."
    scheme, sep, rest = text.partition("://")
    if not sep or scheme not in SCHEMES:
        raise CampaignInputError(f"scheduler: {example} (scheme {' or '.join(SCHEMES)}), got {shown!r}")
    host, colon, port_text = rest.rstrip("/").rpartition(":")
    host = host.strip("[]")
    if not colon or not host or not port_text.isdigit() or not 0 < int(port_text) < 65536:
        raise CampaignInputError(f"scheduler: {example} (a host and a port 1-65535), got {shown!r}")
    return host, int(port_text)


def _connect(scheduler: str, timeout: float = CONNECT_TIMEOUT_S):
    from distributed import Client

    host, port = _scheduler_address(scheduler)
    try:  # fail fast: a refused port answers at once, a dead host within the probe timeout
        socket.create_connection((host, port), timeout=PROBE_TIMEOUT_S).close()
    except OSError as exc:
        if isinstance(exc, TimeoutError):
            reason = f"no answer within {PROBE_TIMEOUT_S:g} s"
        else:
            reason = exc.strerror or type(exc).__name__
        raise CampaignInputError(f"scheduler: cannot reach {scheduler!r} ({reason})") from None
    try:
        return Client(scheduler, timeout=timeout, set_as_default=False)
    except Exception as exc:  # something answers on that port but it is not a Dask scheduler
        raise CampaignInputError(f"scheduler: cannot connect to {scheduler!r} within {timeout:g} s "
                                 f"({type(exc).__name__}: {' '.join(str(exc).split())[:200]})") from None


def _machine() -> dict[str, Any]:
    import psutil

    return {"cores": os.cpu_count(), "memory_gb": round(psutil.virtual_memory().total / 1e9, 2),
            "python": platform.python_version(), "platform": platform.platform()}


def _command(profiles, rates, axes, runs, workers, scheduler, out_dir, seed, time_limit_s, engine, keep_bags,
             scenario, faults=(), phase="uniform", sets=()) -> str:
    parts = ["./avrd", "campaign", "--profiles", ",".join(profiles), "--rates", ",".join(map(num_text, rates)),
             "--axes", ",".join(axes), "--runs", str(runs), "--workers", str(workers)]
    if scheduler:
        parts += ["--scheduler", scheduler]
    parts += ["--out", str(out_dir), "--seed", str(seed), "--time-limit", num_text(time_limit_s), "--engine", engine]
    if keep_bags:
        parts.append("--keep-bags")
    if scenario != "nominal":
        parts += ["--scenario", scenario]
    for item in faults:
        parts += ["--faults", item.removeprefix("faults.")]
    if phase != "uniform":
        parts += ["--phase", phase]
    for item in sets:
        parts += ["--set", item]
    return shlex.join(parts)


def _now() -> str:
    return dt.datetime.now(dt.UTC).astimezone().isoformat(timespec="seconds")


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
        self.docked += row.get("outcome") == Outcome.DOCKED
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
    faults: Sequence[str] = (),
    phase: str = "uniform",
    sets: Sequence[str] = (),
) -> dict[str, Any]:
    """Run every (profile, axis, rate, index) not yet in ``out_dir/results.jsonl``; return the summary.

    Raises ValueError naming the option, before anything runs or is written, for bad input (unknown profile,
    axis or engine; empty, negative or non-numeric rates; runs or workers < 1; an unreachable scheduler).
    """
    profiles = parse_names(profiles, PROFILES, "profiles")
    axes = parse_names(axes, AXES, "axes")
    rates = parse_rates(rates)
    runs = _positive_int(runs, "runs")
    workers = _positive_int(workers, "workers")
    if engine not in ENGINES:
        raise CampaignInputError(f"engine: must be one of {', '.join(ENGINES)}, got {engine!r}")
    time_limit_s = _positive_float(time_limit_s, "time_limit_s")
    faults = parse_faults(faults)
    sets = parse_sets(sets)
    if phase not in PHASES:
        raise CampaignInputError(f"phase: must be one of {', '.join(PHASES)}, got {phase!r}")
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
                 fail_run_ids=fail_run_ids, faults=faults, phase=phase, sets=sets)
    _check_scenarios(specs)
    identity = {"campaign_seed": int(campaign_seed), "time_limit_s": time_limit_s, "engine": engine,
                "scenario": scenario, "faults": faults, "phase": phase, "sets": sets}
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
                                engine, keep_bags, scenario, faults, phase, sets),
            "engine": engine, "scenario": scenario, "faults": faults, "phase": phase, "sets": sets,
            "run_timeout_s": run_timeout_s,
            "keep_bags": keep_bags, "resumed": bool(previous), "skipped_runs": len(done_rows), "total_runs": len(specs)}
    _write_json(out / CAMPAIGN, meta)

    new_rows: list[dict[str, Any]] = []
    bar = _ProgressBar(len(specs), len(done_rows), sum(r.get("outcome") == Outcome.DOCKED for r in done_rows),
                       progress)
    cluster = None
    scratch: tempfile.TemporaryDirectory | None = None
    runs_started = runs_finished = None
    try:
        if todo:
            if client is None:
                scratch = tempfile.TemporaryDirectory(prefix="avrd-dask-")
                cluster, client = _local_cluster(workers, scratch.name)
            with contextlib.suppress(Exception):  # worker start-up, not run time: imports before the first run
                client.run(warm_worker, engine)  # (each worker once; on a cluster's workers, idempotent)
            runs_started = time.monotonic()
            new_rows = _execute_all(client, todo, results, bar)
            runs_finished = time.monotonic()
    finally:
        with _sigint_ignored():  # a second Ctrl-C must not leave the cluster's processes running
            bar.close()
            if client is not None:
                with contextlib.suppress(Exception):
                    client.close()
            if cluster is not None:
                with contextlib.suppress(Exception):
                    cluster.close()
            if scratch is not None:
                with contextlib.suppress(OSError):
                    scratch.cleanup()
    wall = round(time.monotonic() - started_wall, 3)
    meta.update(finished=_now(), wall_time_s=wall)
    _write_json(out / CAMPAIGN, meta)

    order = {s.run_id: i for i, s in enumerate(specs)}
    rows = sorted(done_rows + new_rows, key=lambda r: order.get(r["run_id"], len(order)))
    by_status = {k: sum(r.get("status") == k for r in rows) for k in ("ok", "failed", "timeout")}
    return {
        "out_dir": str(out), "results": str(results), "total": len(specs), "ran": len(new_rows),
        "skipped": len(done_rows), "docked": sum(r.get("outcome") == Outcome.DOCKED for r in rows),
        "status": by_status, "cells": cell_summary(rows), "memory": memory_profile(read_results(results)),
        "wall_time_s": wall,
        "runs_wall_s": round(runs_finished - runs_started, 3) if runs_started and runs_finished else 0.0,
        "workers": workers, "engine": engine,
    }


@contextlib.contextmanager
def _sigint_ignored():
    """SIGINT ignored in this block (main thread only; elsewhere a no-op). Processes started inside inherit the
    ignored disposition across exec, and Python (and asyncio) then install no KeyboardInterrupt handler in them."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def _local_cluster(workers: int, local_directory: str | None = None):
    """A process cluster whose processes ignore SIGINT (see the module docstring) and keep their scratch space
    in ``local_directory``."""
    import logging

    import dask
    from distributed import Client, LocalCluster

    settings = {"temporary-directory": local_directory} if local_directory else {}
    with _sigint_ignored(), dask.config.set(settings):  # the scheduler's scratch space too, not only the workers'
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR, local_directory=local_directory)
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


def throughput(runs: int = 4, workers: int = 2, engine: str = "graph", scenario: str = "short_oracle",
               time_limit_s: float | None = None) -> dict[str, Any]:
    """Runs per minute per worker: a tiny campaign of ``scenario`` at 1000 deg/h pitch (``short_oracle``: at rest,
    200 s; others: the campaign's default time limit), start-up excluded from the rate."""
    rate = 0.0 if scenario == "short_oracle" else 1000.0
    limit = time_limit_s if time_limit_s is not None else (200.0 if scenario == "short_oracle" else 400.0)
    with tempfile.TemporaryDirectory(prefix="avrd-throughput-") as tmp:
        r = run_campaign(["phase3"], [rate], ["pitch"], runs, tmp, workers=workers, time_limit_s=limit,
                         engine=engine, progress=False, scenario=scenario)
        rows = read_results(pathlib.Path(tmp) / RESULTS)
    minutes = r["runs_wall_s"] / 60.0
    per_min = runs / minutes if minutes > 0 else None
    walls = [x["wall_time_s"] for x in rows if x.get("wall_time_s") is not None]
    return {"runs": runs, "workers": workers, "engine": engine, "scenario": scenario, "rate_deg_h": rate,
            "docked": r["docked"], "failed": r["status"]["failed"], "campaign_wall_s": r["wall_time_s"],
            "runs_wall_s": r["runs_wall_s"], "runs_per_minute": per_min,
            "runs_per_minute_per_worker": per_min / workers if per_min else None,
            "mean_run_wall_s": float(np.mean(walls)) if walls else None}

"""``./avrd run``: one docking, recorded to a bag; a live progress line, then a summary (or one JSON line)."""
from __future__ import annotations

import argparse
import contextlib
import json
import pathlib
import sys
from typing import Any

from ..results import RunResult
from .args import add_scenario_args, caller_path, scenario_from_args


def add_parser(sub) -> None:
    p = sub.add_parser("run", help="one docking run, recorded to an MCAP bag under bags/")
    add_scenario_args(p)
    p.add_argument("--mode", choices=["single", "multi"], default="single",
                   help="single: all nodes on one executor; multi: one process per node")
    p.add_argument("--bag", default=None, help="bag directory to write (must not exist; relative to where you are; "
                                              "default bags/<name>-... in the checkout)")
    p.add_argument("--json", action="store_true", help="print one JSON object on the last line")
    p.set_defaults(func=cmd_run)


def cmd_run(args: argparse.Namespace) -> int:
    from .. import runner

    scenario = scenario_from_args(args)
    bag = caller_path(args.bag) if args.bag else runner.default_bag_dir(scenario)
    runner.check_bag_dir(bag)  # before the progress bar and the ROS context: bad input starts nothing
    progress = None if args.json else _Progress(scenario.run.time_limit_s)
    try:
        result = runner.run(scenario, mode=args.mode, bag_dir=bag, on_status=progress.update if progress else None)
    except BaseException:
        _close(progress)
        raise
    with _signals_deferred():  # the run is over: a late Ctrl-C must not lose its result line
        _close(progress)
        try:
            if args.json:
                print(json.dumps(result.to_json()))
            else:
                print_summary(result)
            sys.stdout.flush()
        except OSError:  # SIGHUP: the terminal is gone; the bag is closed, the exit status still says what happened
            pass
    return 1 if result.aborted else 0


def _close(progress) -> None:
    if progress:
        with contextlib.suppress(OSError):  # the terminal may be gone (SIGHUP)
            progress.close()


@contextlib.contextmanager
def _signals_deferred():
    """SIGINT, SIGTERM and SIGHUP are ignored while the finished run's result is printed (main thread only)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {sig: signal.signal(sig, signal.SIG_IGN) for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


class _Progress:
    """A one-line live view of the run (sim time, cycle) on stderr."""

    def __init__(self, time_limit_s: float) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        self.limit = time_limit_s
        self.p = Progress(TextColumn("[bold]docking[/] {task.description}"), BarColumn(), TimeElapsedColumn(),
                          transient=True, console=Console(stderr=True))
        self.task = self.p.add_task("starting", total=self.limit)
        self.p.start()

    def update(self, status: dict[str, Any]) -> None:
        t = status.get("sim_time_s")
        desc = f"cycle {status.get('cycle')}" + (f", t = {t:6.1f} s, fuel {status.get('fuel_used_kg', 0):5.1f} kg"
                                                 if t is not None else "")
        self.p.update(self.task, completed=min(t or 0.0, self.limit), description=desc)

    def close(self) -> None:
        self.p.stop()


def print_summary(r: RunResult) -> None:
    def f(v: float | None, unit: str = "", fmt: str = "{:.3f}") -> str:
        return "—" if v is None or v != v else fmt.format(v) + unit

    print(f"outcome            {r.outcome.value}" + (f"  ({r.detail})" if r.detail else ""))
    print(f"sim time           {f(r.sim_time_s, ' s', '{:.1f}')}   ({r.cycles} cycles)")
    print(f"fuel used          {f(r.fuel_used_kg, ' kg', '{:.2f}')}")
    print(f"misalignment       {f(r.misalignment_deg, ' deg', '{:.2f}')}")
    print(f"lateral miss       {f(r.lateral_miss_m, ' m')}")
    print(f"closing speed      {f(r.closing_speed_mps, ' m/s')}")
    print(f"wall time          {f(r.wall_time_s, ' s', '{:.2f}')}   (real-time factor {r.realtime_factor}, "
          f"mode {r.engine}, guidance {r.guidance}, profile {r.profile})")
    print(f"bag                {next(pathlib.Path(str(r.bag)).glob('*.mcap'), r.bag)}   (open this .mcap in Foxglove; "
          "layout src/avrd_bringup/foxglove/avrd-layout.json)")

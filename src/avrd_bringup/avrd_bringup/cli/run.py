"""``./avrd run``: one docking, recorded to a bag; a live progress line, then a summary (or one JSON line).

``--external NODE`` leaves a slot to the user and prints the ``join:`` line their process needs (before the run
waits for it); ``--live`` serves the run to Foxglove on 127.0.0.1 (the ``live:`` line gives the address), paced to
``--pace`` times real time (1 by default when live). Both lines go to stdout before the run, so the summary (or
the ``--json`` object) is still the last thing printed. Bad input — an unknown slot, a bad pace, a busy port — is
refused before anything is started or written (exit 2).
"""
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
    p.add_argument("--external", action="append", default=[], metavar="NODE",
                   choices=["sim", "vision", "position_filter", "attitude_filter", "guidance"],
                   help="leave this node to you (repeatable): the run prints a 'join:' line with the environment "
                        "your process needs, waits run.discovery_timeout_s for it, then runs (docs/node-contract.md)")
    p.add_argument("--live", action="store_true",
                   help="also serve the run to Foxglove (WebSocket on 127.0.0.1, see --port), paced (see --pace)")
    p.add_argument("--pace", type=float, default=None, metavar="X",
                   help="run at most X times real time (default with --live: 1; without: as fast as it goes)")
    p.add_argument("--port", type=int, default=None, metavar="PORT",
                   help="--live: the WebSocket port on 127.0.0.1 (default 8765; 0: any free port)")
    p.set_defaults(func=cmd_run)


def cmd_run(args: argparse.Namespace) -> int:
    from avrd_common import topics as tp
    from avrd_common.schema import ConfigError

    from .. import runner

    scenario = scenario_from_args(args)
    external = runner.external_nodes(scenario, args.external)
    if args.port is not None and not args.live:
        raise ConfigError("--port", "is the --live server's port: add --live")
    pace = args.pace if args.pace is not None else (1.0 if args.live and tp.SIM not in external else None)
    runner.check_pace(pace, external)
    bag = caller_path(args.bag) if args.bag else runner.default_bag_dir(scenario)
    runner.check_bag_dir(bag)  # before the progress bar and the ROS context: bad input starts nothing
    live = _start_live(args.port) if args.live else None  # a busy port is bad input too, still nothing written
    progress = None
    try:
        if live is not None:
            _say(f"live: {live.url} (Foxglove: Open connection, Foxglove WebSocket; layout "
                 f"src/avrd_bringup/foxglove/avrd-layout.json; {_pace_text(pace)})")
        progress = None if args.json else _Progress(scenario.run.time_limit_s)
        result = runner.run(scenario, mode=args.mode, bag_dir=bag, on_status=progress.update if progress else None,
                            external=external, on_join=progress.say if progress else _say, live=live, pace=pace)
    except BaseException:
        _close(progress)
        if live is not None:
            live.close(linger_s=0.0)
        raise
    with _signals_deferred():  # the run is over: a late Ctrl-C must not lose its result line
        if live is not None:
            live.close()  # after a short linger: the last messages reach the viewers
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


def _start_live(port: int | None):
    from ..live import DEFAULT_PORT, LiveServer

    return LiveServer(DEFAULT_PORT if port is None else port)


def _pace_text(pace: float | None) -> str:
    return "unpaced" if pace is None else f"paced to {pace:g}x real time"


def _say(line: str) -> None:
    """One line on stdout, at once (a script reading the ``join:`` line must not wait for the buffer)."""
    print(line, flush=True)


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
        # stdout is not redirected into the bar's console (stderr): a line printed during the run (the join line)
        # must reach stdout whole, unwrapped, even when only stderr is a terminal (see say)
        self.p = Progress(TextColumn("[bold]docking[/] {task.description}"), BarColumn(), TimeElapsedColumn(),
                          transient=True, console=Console(stderr=True), redirect_stdout=False)
        self.task = self.p.add_task("starting", total=self.limit)
        self.p.start()

    def update(self, status: dict[str, Any]) -> None:
        t = status.get("sim_time_s")
        desc = f"cycle {status.get('cycle')}" + (f", t = {t:6.1f} s, fuel {status.get('fuel_used_kg', 0):5.1f} kg"
                                                 if t is not None else "")
        self.p.update(self.task, completed=min(t or 0.0, self.limit), description=desc)

    def say(self, line: str) -> None:
        """Print one line on stdout above the bar: the bar is taken down for it (transient) and put back."""
        self.p.stop()
        _say(line)
        self.p.start()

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
    if r.faults:
        print(f"injected faults    {'  '.join(r.faults)}")
    print(f"wall time          {f(r.wall_time_s, ' s', '{:.2f}')}   (real-time factor {r.realtime_factor}, "
          f"mode {r.engine}, guidance {r.guidance}, profile {r.profile})")
    print(f"bag                {next(pathlib.Path(str(r.bag)).glob('*.mcap'), r.bag)}   (open this .mcap in Foxglove; "
          "layout src/avrd_bringup/foxglove/avrd-layout.json)")

"""SIGTERM and SIGHUP as Ctrl-C: one context manager for the CLI and the campaign driver."""
from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator


@contextlib.contextmanager
def stop_signals_interrupt() -> Iterator[None]:
    """SIGTERM and SIGHUP raise KeyboardInterrupt in the main thread while inside, so a command stops the way Ctrl-C
    stops it (one line, status 1; a campaign closes its cluster) instead of being killed wherever it is. A run
    replaces these with its own handlers while the graph is up (runner.py). Main thread only (elsewhere a no-op: a
    test may call main() from another thread)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise KeyboardInterrupt(signal.Signals(signum).name)

    old = {sig: signal.signal(sig, handler) for sig in (signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)

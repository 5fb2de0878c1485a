"""Each run gets its own ROS domain and localhost-only discovery, so parallel runs never cross-talk.

Domains are handed out through lock files (``flock``), so two runs started at the same moment on one
machine — from two shells, a campaign's workers, or pytest-xdist — never share one. IDs 1–101 stay clear
of the ephemeral port range (shared/notes/ros-from-pypi.md: 233+ kills the process).
"""
from __future__ import annotations

import contextlib
import fcntl
import os
import pathlib
from collections.abc import Iterator

LOCK_DIR = pathlib.Path(os.environ.get("AVRD_DOMAIN_LOCK_DIR", "/tmp/avrd-domains"))
DOMAINS = range(1, 102)


def ros_env(domain: int) -> dict[str, str]:
    """Environment for a node process of this run."""
    env = {k: v for k, v in os.environ.items() if k != "ROS_LOCALHOST_ONLY"}  # deprecated; overrides the new vars
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    return env


@contextlib.contextmanager
def domain_lease(preferred: int | None = None) -> Iterator[int]:
    """Hold a domain ID for the duration of a run."""
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    order = list(DOMAINS)
    if preferred is not None:
        order = [preferred] + [d for d in order if d != preferred]
    else:  # spread concurrent runs: start from a pid-dependent offset
        k = os.getpid() % len(order)
        order = order[k:] + order[:k]
    for domain in order:
        fh = open(LOCK_DIR / f"{domain}.lock", "w")
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.close()
            continue
        try:
            yield domain
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)
            fh.close()
        return
    raise RuntimeError(f"no free ROS domain in {DOMAINS.start}-{DOMAINS.stop - 1} (too many runs at once?)")

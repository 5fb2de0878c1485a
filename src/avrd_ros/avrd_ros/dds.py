"""The DDS side of isolation: every AVRD participant talks over loopback only (no socket on 0.0.0.0 or on an
external interface), through the Fast DDS profile shipped with this package (``config/fastdds_localhost.xml``).

Why a profile and not ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` alone: that setting only restricts *discovery*
(initial peer 127.0.0.1, no multicast); the transport still binds its sockets to every interface, and
rmw_fastrtps adds an "any address" unicast locator of its own. The profile disables the builtin transports and
whitelists 127.0.0.1; the discovery range is then SYSTEM_DEFAULT, which leaves the profile in charge.

Fast DDS loads the profile once per process, when the first participant is created, so :func:`dds_env` must be in
the environment before the first ``rclpy.init`` of a process (the runner and the node processes do that; the
test suite sets it for its whole session). This module imports no ROS package.
"""
from __future__ import annotations

import os
import pathlib

PROFILE_FILE = "fastdds_localhost.xml"
PROFILE_VARS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")  # Fast DDS 2.x, 3.x
REMOVED_VARS = ("ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS", "ROS_DISCOVERY_SERVER", "ROS_SUPER_CLIENT")
"""Variables that would override the profile (deprecated localhost-only switch, static peers, discovery server)."""


def profile_path() -> pathlib.Path:
    """The installed profile (``share/avrd_ros/config``), else the one in the source tree (symlink installs)."""
    candidates = []
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        try:
            candidates.append(pathlib.Path(get_package_share_directory("avrd_ros")) / "config" / PROFILE_FILE)
        except PackageNotFoundError:
            pass
    except ImportError:  # no ROS environment: the source tree's copy
        pass
    candidates.append(pathlib.Path(__file__).resolve().parents[1] / "config" / PROFILE_FILE)
    for path in candidates:
        if path.is_file():
            return path
    raise FileNotFoundError(f"the Fast DDS profile {PROFILE_FILE} is missing (looked in "
                            f"{', '.join(str(p) for p in candidates)}): refusing to start DDS on every interface")


def dds_env() -> dict[str, str]:
    """The variables that select the loopback-only profile (to merge into a process's environment)."""
    path = str(profile_path())
    return {**{var: path for var in PROFILE_VARS}, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT",
            "RMW_IMPLEMENTATION": "rmw_fastrtps_cpp"}


def apply_to_environ() -> None:
    """Put :func:`dds_env` into ``os.environ`` and drop the variables that would override it."""
    for var in REMOVED_VARS:
        os.environ.pop(var, None)
    os.environ.update(dds_env())

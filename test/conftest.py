"""Suite-wide: the folders whose tests need the built ROS workspace are skipped, with the reason, without it.

``./avrd test`` builds and sources the workspace, so there everything runs; a plain
``.venv/bin/python -m pytest test/sim`` still runs the pure-core tests.
"""
from __future__ import annotations

import pytest

NEEDS_WORKSPACE = ("test/ros", "test/campaign")

try:
    import rclpy  # noqa: F401

    import avrd_msgs.msg  # noqa: F401

    HAVE_WORKSPACE = True
except ImportError:  # plain pytest without the colcon environment
    HAVE_WORKSPACE = False


def pytest_collection_modifyitems(config, items):
    if HAVE_WORKSPACE:
        return
    skip = pytest.mark.skip(reason="needs the built ROS workspace: run through ./avrd test")
    for item in items:
        if any(part in str(item.fspath) for part in NEEDS_WORKSPACE):
            item.add_marker(skip)

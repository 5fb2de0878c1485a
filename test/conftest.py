"""Suite-wide: tests marked ``ros`` need the built ROS workspace (rclpy, avrd_msgs) and are skipped without it.

``./avrd test`` builds and sources the workspace, so there everything runs; a plain
``.venv/bin/python -m pytest test -m "not ros"`` runs everything else (the pure cores, the no-ROS pipeline, the
pure campaign and the report) without ROS. Markers: ``ros`` (needs the workspace), ``slow`` (more than a few
seconds): ``./avrd test -m "not slow"`` for a quick pass.
"""
from __future__ import annotations

import pytest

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
        if item.get_closest_marker("ros") is not None:
            item.add_marker(skip)

"""Fixtures for the ROS integration tests: they need the built workspace (./avrd test provides it)."""
from __future__ import annotations

import pytest

try:
    import rclpy  # noqa: F401

    import avrd_msgs.msg  # noqa: F401

    HAVE_ROS = True
except ImportError:  # plain pytest without the colcon environment
    HAVE_ROS = False


def pytest_collection_modifyitems(config, items):
    if HAVE_ROS:
        return
    skip = pytest.mark.skip(reason="needs the built ROS workspace: run through ./avrd test")
    for item in items:
        if "test/ros" in str(item.fspath):
            item.add_marker(skip)


@pytest.fixture
def bag_path(tmp_path):
    return tmp_path / "bag"

"""Fixtures for the ROS integration tests (the workspace check is in test/conftest.py)."""
from __future__ import annotations

import pytest


@pytest.fixture
def bag_path(tmp_path):
    return tmp_path / "bag"

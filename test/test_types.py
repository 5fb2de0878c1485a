"""The functional cores type-check with the pinned mypy (pyproject.toml's ``[tool.mypy]``); the ROS shell is not."""
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]

CHECKED = [
    "src/avrd_common/avrd_common",
    "src/avrd_sim/avrd_sim/core",
    "src/avrd_vision/avrd_vision/core",
    "src/avrd_estimation/avrd_estimation/core",
    "src/avrd_guidance/avrd_guidance/core",
    "src/avrd_bringup/avrd_bringup/pipeline.py",
    "src/avrd_bringup/avrd_bringup/assembly.py",
    "src/avrd_bringup/avrd_bringup/scenario.py",
    "src/avrd_bringup/avrd_bringup/results.py",
]


@pytest.mark.slow  # ~6 s without a mypy cache
def test_mypy_passes_on_the_cores():
    r = subprocess.run([sys.executable, "-m", "mypy", *CHECKED], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-6000:] + r.stderr[-2000:]

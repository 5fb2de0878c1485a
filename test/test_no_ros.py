"""The functional core runs without ROS: every ``*/core/**`` module and the pure pipeline import, and a short
scenario runs to an outcome, in a process where importing rclpy, avrd_msgs, any ``*_msgs``/``rosidl*`` package
(or the ROS adapter) raises ImportError."""
from __future__ import annotations

import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
PURE_PACKAGES = ("avrd_common", "avrd_sim", "avrd_vision", "avrd_estimation", "avrd_guidance", "avrd_bringup")

BLOCKER = r'''
import importlib.abc, sys

class NoRos(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        top = name.split(".")[0]
        if (top in ("rclpy", "avrd_msgs", "avrd_ros", "builtin_interfaces", "ament_index_python", "rosbags")
                or top.endswith("_msgs") or top.startswith("rosidl") or top.startswith("rmw")):
            raise ImportError(f"ROS is blocked in this test: {name}")
        return None

sys.meta_path.insert(0, NoRos())
for p in PATHS:
    sys.path.insert(0, p)
'''


def _core_modules() -> list[str]:
    mods = []
    for pkg in PURE_PACKAGES:
        base = ROOT / "src" / pkg
        for path in sorted((base / pkg).rglob("*.py")):
            rel = path.relative_to(base).with_suffix("")
            parts = rel.parts
            if "core" in parts or pkg == "avrd_common":
                mods.append(".".join(p for p in parts if p != "__init__"))
    return mods


def test_the_cores_and_the_pure_pipeline_run_with_ros_blocked():
    paths = [str(ROOT / "src" / p) for p in PURE_PACKAGES]
    modules = _core_modules()
    assert len(modules) > 40, modules
    code = BLOCKER.replace("PATHS", repr(paths)) + f'''
import importlib
for m in {modules!r}:
    importlib.import_module(m)
try:
    import rclpy  # noqa: F401
    raise SystemExit("the blocker does not work")
except ImportError:
    pass
from avrd_bringup import pipeline, scenario
from avrd_bringup.analysis import batch, filter_check, measurement_errors  # noqa: F401
from avrd_bringup.campaign import plan, summary, task  # noqa: F401
from avrd_bringup.report import build  # noqa: F401
r = pipeline.run_pure(scenario.load("short_oracle"))
print("OUTCOME", r.outcome.value, round(r.sim_time_s, 3))
'''
    env = {"PATH": "/usr/bin:/bin", "PYTHONNOUSERSITE": "1", "HOME": str(ROOT)}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    assert "OUTCOME docked" in r.stdout, r.stdout

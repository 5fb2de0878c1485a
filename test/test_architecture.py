"""The architecture the project holds to, checked on the source (not by convention):

* the algorithm packages do not import the truth package, and the common package imports no stage package;
* the vision stage's flight software never sees the truth types (only the camera sensor model does);
* the nodes and the stage factories hold no literal defaults: every default lives in the scenario schema.
"""
from __future__ import annotations

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
SRC = ROOT / "src"


def _imports(path: pathlib.Path) -> set[str]:
    tree = ast.parse(path.read_text())
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
    return out


def _py(package: str) -> list[pathlib.Path]:
    return sorted((SRC / package / package).rglob("*.py"))


@pytest.mark.parametrize("package", ["avrd_vision", "avrd_estimation", "avrd_guidance"])
def test_algorithm_packages_do_not_import_the_truth_package(package):
    bad = [(p.name, m) for p in _py(package) for m in _imports(p) if m.split(".")[0] == "avrd_sim"]
    assert not bad, bad


def test_the_common_package_imports_no_stage_package_and_no_ros():
    forbidden = {"avrd_sim", "avrd_vision", "avrd_estimation", "avrd_guidance", "avrd_bringup", "avrd_ros", "rclpy",
                 "avrd_msgs"}
    bad = [(p.name, m) for p in _py("avrd_common") for m in _imports(p) if m.split(".")[0] in forbidden]
    assert not bad, bad


def test_vision_flight_software_never_sees_the_truth():
    truth_names = {"CycleInput", "FlashTruth", "ChaseTruth", "TargetTruth"}
    core = SRC / "avrd_vision" / "avrd_vision" / "core"
    flight = [core / "measure.py", core / "centroid.py", core / "frames.py",
              *sorted((core / "interpretation").glob("*.py"))]
    for path in flight:
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                names = {a.name for a in node.names}
                assert not names & truth_names, f"{path.name} imports truth types {names & truth_names}"
                assert node.module not in (".sensor", "sensor", ".render", "render") and not (
                    node.level and node.module in ("sensor", "render", "visibility")), f"{path.name}: {node.module}"


def _node_files() -> list[pathlib.Path]:
    files = []
    for pkg in ("avrd_sim", "avrd_vision", "avrd_estimation", "avrd_guidance", "avrd_ros"):
        base = SRC / pkg / pkg
        files += sorted(base.glob("*node*.py")) + sorted(base.glob("stage.py"))
    return files


def test_nodes_and_factories_hold_no_literal_defaults():
    """No ``.get(key, default)`` on the scenario and no literal default parameters in the ROS shell and the
    factories: a default written there would drift from the schema's (it did: lost_target_after_s 0 vs 400)."""
    files = _node_files()
    assert len(files) >= 10, files
    problems = []
    for path in files:
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "get"
                    and len(node.args) >= 2 and ast.unparse(node.func.value) != "os.environ"):
                problems.append(f"{path.name}:{node.lineno}: .get(key, default)")
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                for d in node.args.defaults + [d for d in node.args.kw_defaults if d is not None]:
                    if isinstance(d, ast.Constant) and isinstance(d.value, (int, float)) and not isinstance(
                            d.value, bool):
                        problems.append(f"{path.name}:{node.lineno}: {node.name}() has a literal default {d.value}")
    assert not problems, problems

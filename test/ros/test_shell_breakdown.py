"""tools/shell_breakdown.py: the diagnostic behind the README's account of the one-process overhead still finds every
node's stage (it wraps their ``step``) and prints a round: the stages' time inside the nodes, the shell, outside."""
from __future__ import annotations

import pathlib
import re
import subprocess
import sys

import pytest

pytestmark = pytest.mark.ros

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_one_round_times_every_stage_inside_its_node():
    out = subprocess.run([sys.executable, str(ROOT / "tools" / "shell_breakdown.py"), "--rounds", "1",
                          "--scenario", "short_oracle"], capture_output=True, text=True, timeout=300, check=True).stdout
    steps = re.search(r"stage steps in the nodes ([\d.]+) \(pure ([\d.]+); each, graph/pure: (.*)\)", out)
    assert steps, out
    assert float(steps.group(1)) > 0 and float(steps.group(2)) > 0
    each = {k: (float(g), float(p)) for k, g, p in re.findall(r"(\w+) ([\d.]+)/([\d.]+)", steps.group(3))}
    assert {"sim", "vision", "guidance"} <= each.keys(), out
    # every stage the pure pipeline ran was timed inside its node too (a stage the hook missed reads 0 there)
    assert all(g > 0 for g, p in each.values() if p > 0), out
    assert re.search(r"shell in the callbacks [\d.]+ \(sim [\d.]+.*\), outside them [\d.]+", out), out

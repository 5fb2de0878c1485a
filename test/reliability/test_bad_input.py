"""Bad input (issue 12 §3): refused with exit status 2 and one line naming the field, nothing written, at a
bounded cost — and the YAML edge cases that are not bad input (``1e9``) accepted."""
from __future__ import annotations

import json
import os
import pathlib
import resource
import subprocess
import sys
import time

import pytest

from avrd_bringup import scenario
from avrd_common.schema import ConfigError

ROOT = pathlib.Path(__file__).resolve().parents[2]

ALIAS_BOMB = "chase:\n  initial_position_m: " + "".join(f"&a{i} [" for i in range(9, 0, -1)) + \
    "&a0 [x,x,x,x,x,x,x,x,x]" + "".join(f",{','.join([f'*a{i}'] * 8)}]" for i in range(0, 9)) + "\n"
"""About 400 bytes of YAML whose value has 9^10 (3.5 billion) leaves once its aliases are expanded."""


# --- the scenario loader, without ROS ---------------------------------------------------------------------------

def _load_file(tmp_path, text: str | bytes):
    path = tmp_path / "s.yaml"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return scenario.load(str(path))


@pytest.mark.parametrize("text, value", [("1e9", 1e9), ("2.5E-3", 2.5e-3), ("-4e2", -400.0), (".5e3", 500.0),
                                         ("1.0e+3", 1000.0), ("300", 300.0)])
def test_exponent_numbers_are_floats_as_in_yaml_1_2(tmp_path, text, value):
    s = _load_file(tmp_path, f"chase:\n  initial_position_m: [{text}, 0, 0]\n")
    assert s.chase.initial_position_m[0] == value
    assert scenario.load("nominal", [f"chase.initial_position_m=[{text}, 0, 0]"]).chase.initial_position_m[0] == value


@pytest.mark.parametrize("text, message", [
    ("", "is empty"),
    ("# nothing but a comment\n", "is empty"),
    ("seed: 1\nseed: 2\n", "duplicate key 'seed'"),
    ("run:\n  time_limit_s: 10\n  time_limit_s: 20\n", "duplicate key 'time_limit_s'"),
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe", "not a text file"),
    ("seed: 1\x00\n", "not valid YAML"),
    ("a: &x [*x]\n", "recursive YAML alias"),
    ("[" * 5000 + "]" * 5000, "nested too deeply"),
    ("seed: " + "7" * 400 + "\n", "seed: integer out of range"),
    ("run:\n  time_limit_s: " + "9" * 400 + "\n", "run.time_limit_s: number too large"),
    ("1: a\nx: b\n", "unknown key"),  # keys of two types: sorted() failed on them
])
def test_bad_scenario_files_are_refused_with_one_line(tmp_path, text, message):
    with pytest.raises(ConfigError) as err:
        _load_file(tmp_path, text)
    assert message in str(err.value) and "\n" not in str(err.value), str(err.value)


def test_an_alias_bomb_is_refused_quickly_with_a_short_message(tmp_path):
    assert len(ALIAS_BOMB) < 450, len(ALIAS_BOMB)
    t = time.monotonic()
    with pytest.raises(ConfigError) as err:
        _load_file(tmp_path, ALIAS_BOMB)
    assert time.monotonic() - t < 2.0
    assert "aliases are expanded" in str(err.value) and len(str(err.value)) < 300
    with pytest.raises(ConfigError) as err:  # the same through --set
        scenario.load("nominal", ["chase.initial_position_m=" + ALIAS_BOMB.partition("initial_position_m: ")[2]])
    assert len(str(err.value)) < 400


def test_a_shallow_alias_value_is_quoted_briefly_when_refused():
    """Below the expansion bound, the value is still not printed in full (bounded repr)."""
    text = "&a [" + ", ".join(["zz"] * 50) + "]"
    with pytest.raises(ConfigError) as err:
        scenario.load("nominal", [f"chase.initial_position_m={text}"])
    assert "chase.initial_position_m" in str(err.value) and len(str(err.value)) < 400


def test_a_huge_scenario_file_is_refused_before_it_is_parsed(tmp_path):
    path = tmp_path / "huge.yaml"
    with open(path, "wb") as fh:
        fh.write(b"seed: 1\n")
        fh.truncate(100 * 2**20)  # 100 MB (sparse)
    t = time.monotonic()
    with pytest.raises(ConfigError, match="larger than"):
        scenario.load(str(path))
    assert time.monotonic() - t < 1.0


@pytest.mark.parametrize("name", ["../../../tmp/x", "a/b", ".hidden", "x" * 300, "", "tab\tname", "ünï"])
def test_name_must_be_a_safe_label(name):
    with pytest.raises(ConfigError, match="^name: (must be a label|cannot parse)"):
        scenario.load("nominal", [f"name={name}"])


def test_good_names_pass():
    for name in ("nominal", "short_oracle", "run-2.b", "A" * 64):
        assert scenario.load("nominal", [f"name={name}"]).name == name


# --- the command line -----------------------------------------------------------------------------------------

def _limit_memory():  # the old loader expanded the alias bomb past 2.3 GB: fail, do not eat the machine
    resource.setrlimit(resource.RLIMIT_AS, (8 * 2**30, 8 * 2**30))


def _cli(root: pathlib.Path, *args: str, timeout: float = 60, cwd=None):
    env = dict(os.environ, AVRD_ROOT=str(root))
    t = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "avrd_bringup.cli", *args], env=env, capture_output=True, text=True,
                       timeout=timeout, preexec_fn=_limit_memory, cwd=cwd)
    return r, time.monotonic() - t


def _bad_cases(tmp_path: pathlib.Path) -> dict[str, tuple[list[str], str]]:
    (tmp_path / "binary.yaml").write_bytes(bytes(range(256)) * 8)
    (tmp_path / "bomb.yaml").write_text(ALIAS_BOMB)
    (tmp_path / "empty.yaml").write_text("")
    (tmp_path / "dup.yaml").write_text("seed: 1\nseed: 2\n")
    with open(tmp_path / "huge.yaml", "wb") as fh:
        fh.truncate(100 * 2**20)
    (tmp_path / "a_file").write_text("not a directory")
    return {
        "binary file": (["--scenario", str(tmp_path / "binary.yaml")], "scenario"),
        "alias bomb": (["--scenario", str(tmp_path / "bomb.yaml")], "scenario"),
        "100 MB file": (["--scenario", str(tmp_path / "huge.yaml")], "scenario"),
        "empty file": (["--scenario", str(tmp_path / "empty.yaml")], "scenario"),
        "duplicate keys": (["--scenario", str(tmp_path / "dup.yaml")], "scenario"),
        "400 digits": (["--set", "target.tumble_rate_deg_h=" + "1" * 400], "target.tumble_rate_deg_h"),
        "400-digit seed": (["--set", "seed=" + "3" * 400], "seed"),
        "5000 digits": (["--set", "run.time_limit_s=" + "1" * 5000], "run.time_limit_s"),
        "bag in /proc": (["--bag", "/proc/x"], "--bag"),
        "bag under a file": (["--bag", str(tmp_path / "a_file" / "sub")], "--bag"),
        "bag name too long": (["--bag", str(tmp_path / ("b" * 300))], "--bag"),
        "name 300 chars": (["--set", "name=" + "n" * 300], "name"),
        "name traversal": (["--set", "name=../../../tmp/x"], "name"),
    }


@pytest.mark.ros
def test_each_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path):
    """Every case of the issue, through ``./avrd run``: status 2, one line naming the field, bounded time and
    message, nothing under ``bags/`` (nor beside it: the traversal case would have written ``<root>/../x-seed1-*``)."""
    root = tmp_path / "deep" / "root"
    root.mkdir(parents=True)
    failures = []
    for label, (args, field) in _bad_cases(tmp_path).items():
        r, wall = _cli(root, "run", "--scenario", "short_oracle", *args) if args[0] != "--scenario" else \
            _cli(root, "run", *args)
        err = r.stderr
        ok = (r.returncode == 2 and err.startswith(f"avrd: bad input: {field}") and err.count("\n") == 1
              and len(err) < 1200 and wall < 30)
        if not ok:
            failures.append(f"{label}: exit {r.returncode}, {wall:.1f} s, {len(err)} chars: {err[-300:]!r}")
    assert not failures, "\n".join(failures)
    assert sorted(p.name for p in tmp_path.rglob("*") if "seed" in p.name) == []
    assert not (root / "bags").exists() and sorted(os.listdir(root)) == []


@pytest.mark.ros
def test_relative_paths_are_the_callers_through_the_avrd_script(tmp_path):
    """``./avrd`` changes to the checkout; ``--scenario rel.yaml --bag rel-bag`` still mean the caller's files."""
    (tmp_path / "rel.yaml").write_text("name: rel\nguidance_mode: oracle\nrun:\n  time_limit_s: 3\n")
    r = subprocess.run([str(ROOT / "avrd"), "run", "--scenario", "rel.yaml", "--bag", "rel-bag", "--json"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=180,
                       env={k: v for k, v in os.environ.items() if k != "AVRD_CALLER_CWD"})
    assert r.returncode == 0, r.stderr[-1500:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["scenario"] == "rel" and out["bag"] == str(tmp_path / "rel-bag")
    assert list((tmp_path / "rel-bag").glob("*.mcap"))
    assert not (ROOT / "rel-bag").exists()
    # and a relative --bag that exists already is refused as the caller's
    r = subprocess.run([str(ROOT / "avrd"), "run", "--bag", "rel-bag"], cwd=tmp_path, capture_output=True,
                       text=True, timeout=120, env={k: v for k, v in os.environ.items() if k != "AVRD_CALLER_CWD"})
    assert r.returncode == 2 and str(tmp_path / "rel-bag") in r.stderr

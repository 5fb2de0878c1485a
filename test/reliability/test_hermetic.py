"""Hermetic tests (issue 12 §5): each test has its own, empty temporary directory, for itself and for every
process it starts, so leftovers of other runs in the shared /tmp can neither fail nor pass it."""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile


def _system_tmp() -> str:
    return os.path.realpath("/tmp")


def test_each_test_has_its_own_empty_temporary_directory():
    d = tempfile.gettempdir()
    assert os.path.realpath(d) != _system_tmp() and os.environ["TMPDIR"] == d
    assert os.listdir(d) == [], "a fresh directory per test"
    with open(os.path.join(d, "left-by-this-test"), "w") as fh:  # the next test must not see it
        fh.write("x")


def test_a_second_test_does_not_see_the_first_ones_files():
    assert os.listdir(tempfile.gettempdir()) == []


def test_processes_a_test_starts_inherit_it():
    out = subprocess.run([sys.executable, "-c", "import tempfile; print(tempfile.gettempdir())"], capture_output=True,
                         text=True, check=True).stdout.strip()
    assert out == tempfile.gettempdir()


def test_a_leftover_in_the_shared_tmp_is_invisible():
    """What an interrupted campaign leaves (``/tmp/avrd-<run_id>-*``) is not where the tests look."""
    leftover = tempfile.mkdtemp(prefix="avrd-phase3-pitch-1000-000-", dir=_system_tmp())
    try:
        assert not [p for p in os.listdir(tempfile.gettempdir()) if p.startswith("avrd-")]
    finally:
        os.rmdir(leftover)

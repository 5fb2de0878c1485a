"""Suite-wide: tests marked ``ros`` need the built ROS workspace (rclpy, avrd_msgs) and are skipped without it.

``./avrd test`` builds and sources the workspace, so there everything runs; a plain
``.venv/bin/python -m pytest test -m "not ros"`` runs everything else (the pure cores, the no-ROS pipeline, the
pure campaign and the report) without ROS. Markers: ``ros`` (needs the workspace), ``slow`` (more than a few
seconds): ``./avrd test -m "not slow"`` for a quick pass.

Hermetic (issue 12): the session works in a private temporary directory (``$TMPDIR`` and ``tempfile.tempdir``,
inherited by every process a test starts), and each test in a fresh one of its own, both inside pytest's base
directory (so pytest's retention cleans them up), so what other runs left in the shared ``/tmp`` can neither fail
nor pass a test. The DDS profile is the loopback-only one for every participant a test creates in this
process (Fast DDS reads it once, at the first participant). ``$AVRD_CALLER_CWD``, set by ``./avrd`` for the
command it runs, is dropped: a CLI a test starts takes its paths from its own working directory.
"""
from __future__ import annotations

import os
import pathlib
import tempfile
from collections.abc import Iterator

import pytest

try:
    import rclpy  # noqa: F401

    import avrd_msgs.msg  # noqa: F401

    HAVE_WORKSPACE = True
except ImportError:  # plain pytest without the colcon environment
    HAVE_WORKSPACE = False


def pytest_configure(config):
    os.environ.pop("AVRD_CALLER_CWD", None)
    if HAVE_WORKSPACE:
        try:
            from avrd_ros.dds import apply_to_environ
        except ImportError:  # a checkout without the profile (an older one, to see a test fail there)
            return
        apply_to_environ()


@pytest.fixture(scope="session", autouse=True)
def session_tmpdir(tmp_path_factory) -> Iterator[pathlib.Path]:
    """``$TMPDIR`` for the session (session-scoped fixtures such as the Dask cluster start in it), inside pytest's
    own base directory, so pytest's retention (the last three sessions) removes it like any ``tmp_path``."""
    d = tmp_path_factory.mktemp("session-tmp", numbered=False)
    old = os.environ.get("TMPDIR"), tempfile.tempdir
    os.environ["TMPDIR"] = tempfile.tempdir = str(d)
    yield d
    if old[0] is None:
        os.environ.pop("TMPDIR", None)
    else:
        os.environ["TMPDIR"] = old[0]
    tempfile.tempdir = old[1]


@pytest.fixture(autouse=True)
def own_tmpdir(session_tmpdir, tmp_path_factory, monkeypatch) -> pathlib.Path:
    """A fresh ``$TMPDIR`` for each test (and for the processes it starts)."""
    d = tmp_path_factory.mktemp("tmpdir")
    monkeypatch.setenv("TMPDIR", str(d))
    monkeypatch.setattr(tempfile, "tempdir", str(d))
    return d


def pytest_collection_modifyitems(config, items):
    if HAVE_WORKSPACE:
        return
    skip = pytest.mark.skip(reason="needs the built ROS workspace: run through ./avrd test")
    for item in items:
        if item.get_closest_marker("ros") is not None:
            item.add_marker(skip)

"""Ctrl-C while a compiled module initialises reaches the CLI as ``ImportError: initialization failed`` (pybind11
raises it *from* the KeyboardInterrupt): the CLI says "interrupted" and exits 1 without a traceback, as for any
interruption before the run starts (the soak accepts exactly that); any other ImportError still propagates."""
from __future__ import annotations

import argparse

import pytest


def _args(exc: BaseException) -> argparse.Namespace:
    def func(_args):
        raise exc

    return argparse.Namespace(func=func)


def _import_error_from_interrupt() -> ImportError:
    try:
        raise KeyboardInterrupt
    except KeyboardInterrupt as interrupt:
        err = ImportError("initialization failed")
        err.__cause__ = interrupt
        return err


def test_an_import_interrupted_by_ctrl_c_is_an_interruption(monkeypatch, capsys):
    from avrd_bringup import cli

    monkeypatch.setattr(cli.argparse.ArgumentParser, "parse_args", lambda self, argv=None: _args(
        _import_error_from_interrupt()))
    assert cli.main([]) == 1
    assert "avrd: interrupted" in capsys.readouterr().err
    assert cli._interrupted(_import_error_from_interrupt()) and not cli._interrupted(ImportError("no module"))


def test_any_other_import_error_propagates(monkeypatch):
    from avrd_bringup import cli

    monkeypatch.setattr(cli.argparse.ArgumentParser, "parse_args", lambda self, argv=None: _args(
        ImportError("No module named 'nothing_here'")))
    with pytest.raises(ImportError, match="nothing_here"):
        cli.main([])

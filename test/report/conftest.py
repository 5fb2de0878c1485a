"""Fixtures of the report tests (the campaign data itself is in report_campaign.py)."""
from __future__ import annotations

import pathlib

import pytest
from report_campaign import write_campaign


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> pathlib.Path:
    """The fixed campaign, with its report built once for the module."""
    from avrd_bringup.report import build_report

    d = write_campaign(tmp_path_factory.mktemp("campaign"))
    build_report(d)
    return d

"""Fixtures for the campaign tests: one shared local Dask cluster (the workspace check is in test/conftest.py)."""
from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def scheduler():
    """Address of a 2-worker process cluster shared by the tests (the ``scheduler=`` path of run_campaign)."""
    import logging

    from distributed import LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR)
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()

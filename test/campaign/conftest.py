"""Fixtures for the campaign tests: the built ROS workspace (./avrd test) and one shared local Dask cluster."""
from __future__ import annotations

import pytest

try:
    import avrd_msgs.msg  # noqa: F401  (the pure pipeline's vision stage imports the message types)

    HAVE_WORKSPACE = True
except ImportError:  # plain pytest without the colcon environment
    HAVE_WORKSPACE = False


def pytest_collection_modifyitems(config, items):
    if HAVE_WORKSPACE:
        return
    skip = pytest.mark.skip(reason="needs the built ROS workspace: run through ./avrd test")
    for item in items:
        if "test/campaign" in str(item.fspath):
            item.add_marker(skip)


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

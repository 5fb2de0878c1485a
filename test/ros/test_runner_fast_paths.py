"""The runner stops draining as soon as the last cycle's late answers are in (issue 14 §4: shutdown waits on events,
not on a fixed quiet time), and a run's figures come from what the recorder wrote, the same as from the bag."""
from __future__ import annotations

import pytest

from avrd_common import topics as tp

pytestmark = pytest.mark.ros


def test_answers_in_wants_the_centroids_status_and_images_of_every_cycle():
    from avrd_bringup.runner import _answers_in

    counts = {tp.MEASUREMENT: 11, tp.CENTROIDS: 11, tp.THRUSTER_COMMAND: 11, tp.GUIDANCE_STATUS: 11,
              tp.CAMERA_IMAGE: 2, tp.CAMERA_INFO: 2}  # cycles 0..10, an image every 10 cycles: 0 and 10
    assert _answers_in(counts, 10)
    assert not _answers_in({**counts, tp.CENTROIDS: 10}, 10)
    assert not _answers_in({**counts, tp.GUIDANCE_STATUS: 10}, 10)
    assert not _answers_in({**counts, tp.CAMERA_INFO: 1}, 10)
    assert _answers_in({**counts, tp.CAMERA_IMAGE: 0, tp.CAMERA_INFO: 0}, 0)  # no images asked for
    assert _answers_in({}, 10)  # nothing measured: nothing to wait for


def test_the_figures_from_the_recorded_messages_are_the_bags(tmp_path):
    from avrd_bringup import runner, scenario
    from avrd_bringup.pipeline import consistency_of_bag

    sc = scenario.load("short_oracle")
    r = runner.run(sc, mode="single", bag_dir=tmp_path / "bag")
    assert r.state == "finished"
    figures = consistency_of_bag(tmp_path / "bag", sc)
    assert figures and {k: getattr(r, k) for k in figures} == figures


def test_a_single_process_run_delivers_in_process_and_says_what_its_messages_cost(tmp_path, monkeypatch):
    """The recorder hears the nodes in its process through taps and the nodes one another through in-process
    subscriptions (no DDS between them), the bag still has every message, the run is the one every message through
    DDS gives (``AVRD_INTRA_PROCESS=0``), and it reports the time its messages took inside the callbacks."""
    from avrd_bringup import runner, scenario
    from avrd_bringup.bagread import read_bag
    from avrd_common import topics as tp

    sc = scenario.load("short_oracle")
    r = runner.run(sc, mode="single", bag_dir=tmp_path / "bag")
    assert r.state == "finished"
    bag = read_bag(tmp_path / "bag")
    n = len(bag[tp.RUN_STATUS])
    assert n > 10 and len(bag[tp.CYCLE_TRUTH]) == n - 1 and len(bag[tp.CLOCK]) == n - 1
    msgs = r.messaging_per_cycle_ms
    assert set(msgs) == {"build_serialise", "publish", "record"} and all(v > 0 for v in msgs.values())
    assert sum(msgs.values()) < sum(r.busy_per_cycle_ms_by_stage.values()), "inside the node callbacks"
    monkeypatch.setenv("AVRD_INTRA_PROCESS", "0")
    dds = runner.run(sc, mode="single", bag_dir=tmp_path / "dds")
    assert (dds.outcome, dds.cycles, dds.fuel_used_kg, dds.sim_time_s) == (r.outcome, r.cycles, r.fuel_used_kg,
                                                                            r.sim_time_s)
    track = [[m.position.x, m.position.y, m.position.z] for _, m in bag[tp.CHASE_TRUTH]]
    assert track == [[m.position.x, m.position.y, m.position.z] for _, m in read_bag(tmp_path / "dds")[tp.CHASE_TRUTH]]

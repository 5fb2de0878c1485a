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

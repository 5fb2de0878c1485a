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


def test_the_recorders_fast_mcap_write_writes_what_rosbags_writes(tmp_path):
    """The recorder's own MCAP message write (``recorder._fast_mcap_write``) gives the very bag rosbags' ``write``
    gives: the same .mcap bytes (chunks, indexes, statistics) and metadata.yaml, over more than one chunk."""
    import random

    from rosbags.rosbag2 import StoragePlugin, Writer

    from avrd_bringup.recorder import _fast_mcap_write, avrd_typestore

    store = avrd_typestore()
    rnd = random.Random(3)
    topics = [(t.name, t.type) for t in tp.GRAPH][:6]
    msgs = [(rnd.randrange(len(topics)), 10_000 + 7 * i - rnd.randrange(5), rnd.randbytes(rnd.randrange(8, 3000)))
            for i in range(1500)]  # ~2.2 MB: three chunks
    for name in ("slow", "fast"):
        (tmp_path / name).mkdir()
        with Writer(tmp_path / name / "bag", version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            conns = [writer.add_connection(topic, msgtype, typestore=store) for topic, msgtype in topics]
            fast = _fast_mcap_write(writer) if name == "fast" else None
            assert (fast is not None) == (name == "fast"), "rosbags' MCAP layout changed: the fast path is off"
            for k, ns, data in msgs:
                if fast is None:
                    writer.write(conns[k], ns, data)
                else:
                    fast(conns[k].id, ns, data)
    for file in ("bag.mcap", "metadata.yaml"):  # the same name: the metadata (in both files) names the .mcap
        assert (tmp_path / "fast" / "bag" / file).read_bytes() == (tmp_path / "slow" / "bag" / file).read_bytes(), file

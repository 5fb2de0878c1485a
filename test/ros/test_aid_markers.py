"""Foxglove sees every docking aid and the one in use (issue 13): the scene markers hold each aid's lamps, and each
cycle the sim publishes the lamps of the aid the measurement names, green when it was valid and red when not."""
from __future__ import annotations

import numpy as np
import pytest

from avrd_common import topics as tp

pytestmark = pytest.mark.ros


def test_the_bag_shows_every_aid_and_the_one_measured_each_cycle(tmp_path):
    from avrd_bringup import runner, scenario
    from avrd_bringup.bagread import read_bag
    from avrd_common import geometry as geo
    from avrd_common.aids import AID_SETS, aid_geometries

    sc = scenario.load("nominal", ["run.time_limit_s=30"], profile="modern")
    res = runner.run(sc, mode="single", bag_dir=tmp_path / "bag")
    assert res.outcome is not None and res.cycles and res.cycles > 10
    bag = read_bag(tmp_path / "bag", {tp.MARKERS, tp.AID_MARKER, tp.MEASUREMENT})
    lamps = [g.lamps for g in aid_geometries(geo.Geometry(), AID_SETS["ldef"])]
    aids = {m.id: m for m in bag[tp.MARKERS][0][1].markers if m.ns == "aids"}
    assert sorted(aids) == list(range(len(lamps))) == list(range(7))
    for i, m in aids.items():
        assert np.allclose([[p.x, p.y, p.z] for p in m.points], lamps[i]) and m.header.frame_id == "target"
    meas = {m.cycle: m for _, m in bag[tp.MEASUREMENT]}
    shown = [m for _, m in bag[tp.AID_MARKER]]
    assert len(shown) >= res.cycles - 1 and {m.ns for m in shown} == {"aid_in_use"}
    colours = set()
    for k, m in enumerate(shown):  # one per closed cycle, in order: cycle k's measurement
        got = np.array([[p.x, p.y, p.z] for p in m.points])
        assert np.allclose(got, lamps[meas[k].aid])
        colours.add((meas[k].valid, m.color.g > m.color.r))
    assert all(valid == green for valid, green in colours) and (True, True) in colours

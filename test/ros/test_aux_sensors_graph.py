"""The auxiliary sensors (issue 13) through the graph: their messages round-trip exactly as the pure wire says, and
a run with both on is the same in the pure pipeline, one process and one process per node, bit for bit."""
from __future__ import annotations

import numpy as np
import pytest

from avrd_common import topics as tp

pytestmark = pytest.mark.ros


def _scenario():
    from avrd_bringup import scenario

    # rf_fusion always: the RF update runs every cycle (the default fuses it only when the video is not used)
    return scenario.load("short_oracle", ["guidance_mode=paper", "run.time_limit_s=40",
                                          "target.tumble_rate_deg_h=1000", "estimation.position.rf_fusion=always"],
                         profile="modern")


def test_the_sensor_messages_round_trip_as_the_pure_wire_says():
    from avrd_bringup.assembly import build_stages
    from avrd_common.sensor_types import through_wire
    from avrd_common.types import NavMeasurement, SimInput, ThrusterCommand
    from avrd_estimation.node import accel_from_msg, rf_from_msg
    from avrd_sim.node import accel_to_msg, rf_to_msg

    st = build_stages(_scenario())
    out = st.sim.step(SimInput())
    for _ in range(6):
        ci = out.cycle
        for x, to_msg, from_msg in ((st.sim.rf, rf_to_msg, rf_from_msg), (st.sim.accel, accel_to_msg, accel_from_msg)):
            a, b = through_wire(x), from_msg(to_msg(x))
            for name in a.__dataclass_fields__:
                va, vb = getattr(a, name), getattr(b, name)
                assert np.array_equal(va, vb) and type(va) is type(vb), name
        d = np.zeros(14)
        d[0] = 0.3
        cmd = ThrusterCommand(cycle=ci.cycle, t=ci.t0 + 22 / 30, durations=d)
        out = st.sim.step(SimInput(cmd, NavMeasurement(cycle=ci.cycle, t=ci.t0 + 0.1, valid=True)))


@pytest.mark.slow
def test_pure_single_and_multi_are_bit_identical_with_both_sensors(tmp_path):
    from avrd_bringup import pipeline, runner
    from avrd_bringup.bagread import read_bag

    sc = _scenario()
    pure = pipeline.run_pure(sc, record=True)
    assert sum(h.position.reason.startswith("rf range/direction used") for h in pure.history) > 10
    p = np.array([[*h.position.state, *h.position.cov.reshape(-1)] for h in pure.history])
    for mode in ("single", "multi"):
        res = runner.run(sc, mode=mode, bag_dir=tmp_path / mode)
        assert res.outcome == pure.outcome and res.sim_time_s == pure.sim_time_s, (mode, res)
        assert res.fuel_used_kg == pure.fuel_used_kg
        bag = read_bag(tmp_path / mode)
        assert len(bag[tp.RF]) >= len(pure.history) and len(bag[tp.ACCELEROMETER]) >= len(pure.history)
        g = np.array([[*m.state, *m.covariance] for _, m in bag[tp.POSITION_ESTIMATE]])
        assert np.array_equal(g[: len(p)], p), f"{mode}: the position estimates differ from the pure run"

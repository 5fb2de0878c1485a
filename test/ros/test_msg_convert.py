"""Stage data survive the trip through their messages unchanged (what the nodes rely on)."""
import numpy as np
import pytest

pytestmark = pytest.mark.ros


def test_estimates_round_trip():
    from avrd_common import types as ty
    from avrd_ros import msg_convert as mc

    rng = np.random.default_rng(0)
    p = ty.PositionEstimate(4, 5.1, rng.normal(size=6), rng.normal(size=(6, 6)), True, 3, 1.5, True, "")
    a = ty.AttitudeEstimate(4, 5.1, rng.normal(size=7), rng.normal(size=(7, 7)), False, 1, float("nan"), False, "x")
    p2 = mc.position_from_msg(mc.position_to_msg(p))
    a2 = mc.attitude_from_msg(mc.attitude_to_msg(a))
    assert np.array_equal(p2.state, p.state) and np.array_equal(p2.cov, p.cov) and p2.t == p.t
    assert (p2.cycle, p2.measurement_used, p2.rejected_total, p2.nis, p2.valid) == (4, True, 3, 1.5, True)
    assert np.array_equal(a2.cov, a.cov) and np.isnan(a2.nis) and a2.reason == "x" and not a2.valid


def _same(a, b) -> bool:
    """Field-by-field equality of two stage dataclasses, bit for bit (NaN equal to NaN)."""
    import dataclasses

    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if dataclasses.is_dataclass(x):
            if not _same(x, y):
                return False
        elif isinstance(x, list):
            if len(x) != len(y) or not all(_same(u, v) if dataclasses.is_dataclass(u) else u == v
                                           for u, v in zip(x, y, strict=True)):
                return False
        elif isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            if not np.array_equal(np.asarray(x), np.asarray(y), equal_nan=True):
                return False
        elif isinstance(x, float) and np.isnan(x):
            if not (isinstance(y, float) and np.isnan(y)):
                return False
        elif x != y or type(x) is not type(y):
            return False
    return True


def test_the_pure_wire_is_exactly_what_a_message_round_trip_delivers():
    """avrd_common.wire.through_wire(x) == from_msg(to_msg(x)) for every type that crosses a lockstep topic, with
    the times a run produces (odd multiples of 1/30 s, large and small): the pure pipeline's bit-identity rests
    on it."""
    from avrd_bringup import scenario
    from avrd_bringup.assembly import build_stages
    from avrd_common.types import FilterInput, GuidanceInput, SimInput, VisionInput
    from avrd_common.wire import through_wire
    from avrd_ros import msg_convert as mc

    st = build_stages(scenario.load("nominal", ["target.tumble_rate_deg_h=3000"], seed=4))
    out = st.sim.step(SimInput())
    att = None
    checked = 0
    for _ in range(40):
        ci = out.cycle
        assert _same(through_wire(ci), mc.cycle_from_msg(mc.cycle_to_msg(ci)))
        meas = st.vision.step(VisionInput(through_wire(ci), att)).measurement
        assert _same(through_wire(meas), mc.measurement_from_msg(mc.measurement_to_msg(meas)))
        meas = through_wire(meas)
        pos = st.position_filter.step(FilterInput(meas))
        assert _same(through_wire(pos), mc.position_from_msg(mc.position_to_msg(pos)))
        att = st.attitude_filter.step(FilterInput(meas))
        assert _same(through_wire(att), mc.attitude_from_msg(mc.attitude_to_msg(att)))
        att = through_wire(att)
        cmd = st.guidance.step(GuidanceInput(meas, through_wire(pos), att, through_wire(ci))).command
        assert _same(through_wire(cmd), mc.command_from_msg(mc.command_to_msg(cmd)))
        out = st.sim.step(SimInput(through_wire(cmd), meas))
        checked += 1
        st.position_filter.reset()  # every cycle a fresh start: the filters' step() then needs no command
        st.attitude_filter.reset()
    assert checked == 40


def test_the_measured_aid_round_trips_and_defaults_to_the_docking_face_aid():
    """NavMeasurement.aid (issue 13 §1): which docking aid was measured; 0, the docking-face aid, by default."""
    from avrd_common.types import NavMeasurement
    from avrd_common.wire import through_wire
    from avrd_msgs.msg import NavMeasurement as NavMeasurementMsg
    from avrd_ros import msg_convert as mc

    assert NavMeasurementMsg().aid == 0
    meas = NavMeasurement(cycle=3, t=1.5, valid=True, aid=4)
    assert mc.measurement_from_msg(mc.measurement_to_msg(meas)).aid == 4
    assert through_wire(meas).aid == 4
    assert mc.measurement_from_msg(mc.measurement_to_msg(NavMeasurement(cycle=0, t=0.0, valid=False))).aid == 0


def test_cycle_truth_and_command_round_trip():
    from avrd_bringup import scenario
    from avrd_bringup.assembly import build_stages
    from avrd_common.types import SimInput
    from avrd_ros import msg_convert as mc

    ci = build_stages(scenario.load("nominal")).sim.step(SimInput()).cycle
    back = mc.cycle_from_msg(mc.cycle_to_msg(ci))
    assert back.cycle == ci.cycle and back.lens == ci.lens and len(back.flashes) == 4
    for f, g in zip(ci.flashes, back.flashes, strict=True):
        assert f.lamp == g.lamp and np.array_equal(f.chase.position, g.chase.position)
        assert np.array_equal(f.target.attitude, g.target.attitude) and abs(f.chase.t - g.chase.t) < 1e-9
    from avrd_common.types import ThrusterCommand

    cmd = ThrusterCommand(3, 4.5, np.linspace(0, 1.2, 14), "short", "approach", "")
    c2 = mc.command_from_msg(mc.command_to_msg(cmd))
    assert np.array_equal(c2.durations, cmd.durations) and c2.lens == "short" and c2.mode == "approach"


def test_fast_construction_builds_the_constructors_messages():
    """``msg_convert._new`` (every field set once, no throw-away defaults) gives the message the generated
    constructor gives: equal, and serialised to the same bytes; a call that leaves a field out is the constructor's."""
    from rclpy.serialization import serialize_message

    from avrd_bringup import pipeline, scenario
    from avrd_bringup.assembly import build_stages
    from avrd_common.types import SimInput
    from avrd_ros import msg_convert as mc

    sc = scenario.load("short_oracle")
    r = pipeline.run_pure(sc, record=True)
    ci = build_stages(sc).sim.step(SimInput()).cycle
    built = [mc.cycle_to_msg(ci, 0.25)]
    for h in r.history[:: max(len(r.history) // 5, 1)]:
        built += [mc.measurement_to_msg(h.measurement), mc.position_to_msg(h.position),
                  mc.command_to_msg(h.command), mc.guidance_status_to_msg(h.status),
                  mc.centroids_to_msg(h.measurement, [h.truth.chase.t] * 2),  # two flash times: pads with defaults
                  mc.chase_to_msg(h.truth.chase, h.cycle, 1.5), mc.target_to_msg(h.truth.target, h.cycle)]
        if h.attitude is not None:
            built.append(mc.attitude_to_msg(h.attitude))
    assert built
    original = mc._new

    def constructor(cls, **fields):
        return cls(**fields)

    mc._new = constructor
    try:
        reference = [mc.cycle_to_msg(ci, 0.25)]
        for h in r.history[:: max(len(r.history) // 5, 1)]:
            reference += [mc.measurement_to_msg(h.measurement), mc.position_to_msg(h.position),
                          mc.command_to_msg(h.command), mc.guidance_status_to_msg(h.status),
                          mc.centroids_to_msg(h.measurement, [h.truth.chase.t] * 2),
                          mc.chase_to_msg(h.truth.chase, h.cycle, 1.5), mc.target_to_msg(h.truth.target, h.cycle)]
            if h.attitude is not None:
                reference.append(mc.attitude_to_msg(h.attitude))
    finally:
        mc._new = original
    from avrd_ros import cdr

    def canonical(msg) -> bytes:
        """``msg``'s every field, bit for bit: rclpy's bytes read and written again by rosbags, which zeroes the
        alignment padding that rclpy's serialize_message leaves uninitialised (two equal messages could differ
        there: the flaky byte differences seen before)."""
        return cdr.encode(cdr.decoder(type(msg))(serialize_message(msg)))

    assert len(built) == len(reference)
    for a, b in zip(built, reference, strict=True):
        assert type(a) is type(b)
        assert canonical(a) == canonical(b), type(a).__name__
        assert len(serialize_message(a)) == len(serialize_message(b)), type(a).__name__
    assert mc._new(type(built[0])).cycle == 0, "fields left out: the constructor's defaults"


def test_the_status_detail_is_the_json_dumps_text():
    """The detail's one encoder gives ``json.dumps(…, default=_json_default)``'s very text, numpy values and
    non-finite floats included."""
    import json

    import numpy as np

    from avrd_ros import msg_convert as mc

    extra = {"a": [1.0, float("nan")], "b": np.float64(0.1), "c": np.int64(3), "d": np.array([1.5, -2.0]),
             "e": (1, 2), "f": np.bool_(True), "g": float("inf"), "h": "phase3"}
    assert mc._detail_json(extra) == json.dumps(extra, default=mc._json_default)
    assert json.loads(mc._detail_json(extra))["d"] == [1.5, -2.0]


def test_a_received_message_is_converted_once_and_as_a_fresh_decode_is():
    """The measurement, estimates and command are converted once per received object (the nodes of one process
    share it); the value is the one a freshly decoded copy converts to, and a generated message (no attributes to
    keep it on) is converted every time."""
    from avrd_bringup import pipeline, scenario
    from avrd_ros import cdr
    from avrd_ros import msg_convert as mc

    r = pipeline.run_pure(scenario.load("short_oracle"), record=True)
    h = r.history[len(r.history) // 2]
    checked = 0
    for to_msg, from_msg, value in ((mc.measurement_to_msg, mc.measurement_from_msg, h.measurement),
                                    (mc.position_to_msg, mc.position_from_msg, h.position),
                                    (mc.attitude_to_msg, mc.attitude_from_msg, h.attitude),
                                    (mc.command_to_msg, mc.command_from_msg, h.command)):
        if value is None:
            continue
        raw = mc.wire(to_msg, value)
        received = cdr.decoder(type(to_msg(value)))(raw)  # in-process: the object it was encoded from
        first = from_msg(received)
        assert from_msg(received) is first, to_msg.__name__
        fresh = cdr.typestore().deserialize_cdr(bytes(raw), received.__msgtype__)  # a DDS-delivered copy
        again = from_msg(fresh)
        assert again is not first and _same(again, first), to_msg.__name__
        generated = to_msg(value)
        assert from_msg(generated) is not from_msg(generated) and _same(from_msg(generated), first)
        checked += 1
    assert checked >= 3

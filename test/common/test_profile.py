"""What a profile changes is scenario defaults; the graph's shape follows from the scenario through Wiring."""
import pytest

from avrd_bringup import scenario
from avrd_common import constants as c
from avrd_common import topics as tp
from avrd_common.profile import PROFILE_DEFAULTS, PROFILES
from avrd_common.wiring import Wiring


def _wiring(**top) -> Wiring:
    return Wiring.of(scenario.from_mapping({}, **top).as_dict())


def test_phase2_disables_the_attitude_filter_through_the_wiring():
    assert PROFILES == ("phase3", "phase2", "modern")
    w2 = _wiring(profile="phase2")
    assert w2 == Wiring(oracle=False, attitude_filter=False)
    assert tp.ATTITUDE not in w2.nodes() and w2.vision_inputs() == {"truth", "pos_prior"}
    assert w2.guidance_inputs() == {"meas", "pos"} and tp.ATTITUDE_ESTIMATE not in w2.expected_graph()
    w3 = _wiring(profile="phase3")
    assert w3 == Wiring(oracle=False, attitude_filter=True)
    assert w3.nodes() == [tp.SIM, tp.VISION, tp.POSITION, tp.ATTITUDE, tp.GUIDANCE]
    assert w3.vision_inputs() == {"truth", "pos_prior", "prior"} and w3.guidance_inputs() == {"meas", "pos", "att"}
    oracle = _wiring(guidance_mode="oracle")
    assert oracle.oracle and oracle.guidance_inputs() == {"truth"}
    assert oracle.expected_graph()[tp.CYCLE_TRUTH] == (1, 3)  # vision, recorder and the oracle


def test_modern_is_phase3_guidance_with_the_named_improvements():
    """The modern profile flies the Phase 3 guidance law and switches each improvement on by name (so each can be
    switched back alone)."""
    from avrd_common.profile import guidance_system
    from avrd_guidance.stage import make_guidance

    m = scenario.from_mapping({}, profile="modern")
    assembled = scenario.assemble(m)
    assert guidance_system("modern") == "phase3"
    assert make_guidance(assembled.guidance, "paper", "modern").profile == "phase3"
    assert (m.vision.sensor_model, m.vision.reported_noise, m.vision.motion_model) == ("modern", "geometric",
                                                                                       "predicted")
    assert m.estimation.attitude.q_diag[0] < scenario.from_mapping({}).estimation.attitude.q_diag[0]
    assert _wiring(profile="modern") == Wiring(oracle=False, attitude_filter=True, rf=True, accelerometer=True)
    off = scenario.from_mapping({"sensors": {"rf": {"enabled": False}, "accelerometer": {"enabled": False}}},
                                profile="modern")
    assert Wiring.of(off.as_dict()) == Wiring(oracle=False, attitude_filter=True)
    assert not any(w.rf or w.accelerometer for w in (_wiring(profile="phase3"), _wiring(profile="phase2")))
    back = scenario.from_mapping({"vision": {"motion_model": "centre_lamp"}}, profile="modern")
    assert back.vision.motion_model == "centre_lamp" and back.vision.sensor_model == "modern"
    with pytest.raises(ValueError):
        guidance_system("phase4")


def test_an_explicit_setting_wins_over_the_profile():
    w = Wiring.of(scenario.from_mapping({"estimation": {"attitude": {"enabled": True}}}, profile="phase2").as_dict())
    assert w.attitude_filter
    s = scenario.from_mapping({"chase": {"side_thrust_n": 80.0}}, profile="phase2")
    assert s.chase.side_thrust_n == 80.0 and s.vision.camera == "line128"


@pytest.mark.parametrize("profile, side", [("phase3", c.SIDE_THRUST_PHASE3), ("phase2", c.SIDE_THRUST_PHASE2)])
def test_side_thrust_is_the_chases_and_flight_software_assumes_it(profile, side):
    """The truth's side thrust comes from the profile; the filters' and guidance's vehicle model follow it."""
    s = scenario.from_mapping({}, profile=profile)
    assert s.chase.side_thrust_n == side
    assert s.guidance.vehicle.side_thrust_n is None  # unset until assembled
    a = scenario.assemble(s)
    for vehicle in (a.guidance.vehicle, a.estimation.vehicle):
        assert vehicle.resolved() and vehicle.side_thrust_n == side and vehicle.axial_thrust_n == c.AXIAL_THRUST
        assert vehicle.initial_mass_kg == c.EMPTY_MASS + s.chase.fuel_kg
        assert vehicle.layout().forces[1] == side
    assert PROFILE_DEFAULTS["phase2"]["chase"]["side_thrust_n"] == c.SIDE_THRUST_PHASE2


def test_modern_guidance_settings_are_named_keys_a_set_switches_back():
    from avrd_common.profile import MODERN_GUIDANCE, VARIANTS, split_variant

    m = scenario.from_mapping({}, profile="modern").as_dict()["guidance"]
    p3 = scenario.from_mapping({}, profile="phase3").as_dict()["guidance"]
    for key, value in MODERN_GUIDANCE.items():
        assert m[key] == value and p3[key] != value
    base, sets = split_variant("modern-guidance")
    back = scenario.load("nominal", list(sets), profile=base).as_dict()["guidance"]
    assert all(back[k] == p3[k] for k in MODERN_GUIDANCE)
    assert set(VARIANTS) == {"modern-aids", "modern-rf", "modern-accel", "modern-guidance", "modern-choice"}
    with pytest.raises(ValueError, match="unknown profile"):
        split_variant("modern-nothing")

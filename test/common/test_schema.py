"""The schema refuses bad input with the field's dotted name."""
import pytest

from avrd_common import constants as c
from avrd_common.schema import ConfigError, build, set_dotted
from avrd_common.vehicle import VehicleModel
from avrd_sim.config import ChaseConfig, TargetConfig


def test_defaults_and_valid_values():
    t = build(TargetConfig, {"tumble_axis": "yaw", "tumble_rate_deg_h": 2000})
    assert t.tumble_axis == "yaw" and t.tumble_rate_deg_h == 2000.0
    assert build(TargetConfig, {"tumble_axis": [0, 1, 1]}).tumble_axis == (0.0, 1.0, 1.0)


@pytest.mark.parametrize(
    "data, field",
    [
        ({"tumble_rate": 5}, "target.tumble_rate"),
        ({"tumble_rate_deg_h": -1}, "target.tumble_rate_deg_h"),
        ({"tumble_rate_deg_h": float("nan")}, "target.tumble_rate_deg_h"),
        ({"tumble_rate_deg_h": "fast"}, "target.tumble_rate_deg_h"),
        ({"tumble_rate_deg_h": True}, "target.tumble_rate_deg_h"),
        ({"tumble_axis": "sideways"}, "target.tumble_axis"),
        ({"tumble_axis": [0, 0, 0]}, "target.tumble_axis"),
        ({"initial_ypr_deg": [1, 2]}, "target.initial_ypr_deg"),
    ],
)
def test_refusals_name_the_field(data, field):
    with pytest.raises(ConfigError) as err:
        build(TargetConfig, data, "target")
    assert err.value.field == field
    assert str(err.value).startswith(field)


def test_optional_and_set_dotted():
    assert build(VehicleModel, {"side_thrust_n": None}).side_thrust_n is None
    assert build(VehicleModel, {"side_thrust_n": 45}).side_thrust_n == 45.0
    # the truth's side thrust is a plain float now (the phase2 profile sets 45): None is refused by name
    assert build(ChaseConfig, {}).side_thrust_n == c.SIDE_THRUST_PHASE3
    with pytest.raises(ConfigError) as err:
        build(ChaseConfig, {"side_thrust_n": None}, "chase")
    assert err.value.field == "chase.side_thrust_n"
    d: dict = {}
    set_dotted(d, "chase.fuel_kg", 10)
    assert d == {"chase": {"fuel_kg": 10}}
    with pytest.raises(ConfigError):
        set_dotted({"a": 1}, "a.b", 2)

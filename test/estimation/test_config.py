"""The estimation config sections load through the project schema and refuse bad values by field name."""
import pytest

from avrd_common.schema import ConfigError, build
from avrd_estimation.config import AttitudeFilterConfig, EstimationConfig, PositionFilterConfig


def test_defaults_are_the_report_values():
    cfg = build(EstimationConfig, {})
    assert cfg.position.initial_state == (-300.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert cfg.position.initial_cov_diag == (400.0, 363.0, 363.0, 0.03, 0.03, 0.03)
    assert cfg.attitude.initial_cov_diag == (10.0, 10.0, 10.0, 10.0, 4e6, 4e6, 4e6)
    assert cfg.attitude.q_diag == (5e-5,) * 4 + (4.0,) * 3
    assert len(cfg.position.thrust_sigmas()) == 14


def test_overrides():
    cfg = build(EstimationConfig, {"position": {"thrust_rel_sigma_per_thruster": [0.05] * 14, "gate_enabled": False},
                                   "attitude": {"rk2_form": "as_printed", "max_step_s": 0.25}})
    assert cfg.position.thrust_sigmas() == (0.05,) * 14 and not cfg.position.gate_enabled
    assert cfg.attitude.rk2_form == "as_printed"


@pytest.mark.parametrize(
    "cls, data, field",
    [
        (PositionFilterConfig, {"thrust_rel_sigma_per_thruster": [0.03] * 13}, "est.thrust_rel_sigma_per_thruster"),
        (PositionFilterConfig, {"gate_probability": 1.5}, "est.gate_probability"),
        (PositionFilterConfig, {"initial_cov_diag": [1, 1, 1, 1, 1, 0]}, "est.initial_cov_diag"),
        (PositionFilterConfig, {"initial_state": [0, 0, 0]}, "est.initial_state"),
        (AttitudeFilterConfig, {"initial_state": [0, 0, 0, 2, 0, 0, 0]}, "est.initial_state"),
        (AttitudeFilterConfig, {"rk2_form": "euler"}, "est.rk2_form"),
        (AttitudeFilterConfig, {"q_diag": [-1, 0, 0, 0, 0, 0, 0]}, "est.q_diag"),
        (AttitudeFilterConfig, {"spin": 1}, "est.spin"),
    ],
)
def test_refusals_name_the_field(cls, data, field):
    with pytest.raises(ConfigError) as err:
        build(cls, data, "est")
    assert err.value.field == field

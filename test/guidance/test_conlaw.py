"""CONLAW: attitude and translation laws, deadbands by profile, back-away, and the config schema."""
import dataclasses

import numpy as np
import pytest

from avrd_common import constants as c
from avrd_common.schema import ConfigError, build, field_docs
from avrd_guidance.config import GuidanceConfig
from avrd_guidance.core.conlaw import (
    aid_loss_backaway,
    attitude_control,
    chase_inertia_diag,
    needs_backaway,
    speed_cap,
    translation_control,
)

CFG = GuidanceConfig()
I3 = np.eye(3)


def test_inertia_grows_with_fuel():
    fuel = 200.0
    assert np.allclose(chase_inertia_diag(c.EMPTY_MASS + fuel),
                       np.add(c.EMPTY_INERTIA_DIAG, np.multiply(c.FUEL_INERTIA_PER_KG_DIAG, fuel)))


def test_attitude_quiet_inside_deadbands_and_pd_outside():
    inertia = chase_inertia_diag(2000.0)
    small = np.radians(0.5 * CFG.att_deadband_deg) * np.ones(3)
    assert not attitude_control(small, np.zeros(3), inertia, CFG).any()
    e = np.radians([0.0, 0.0, 6.0])  # 1.5 deg/s command, under the 2 deg/s cap
    h = attitude_control(e, np.zeros(3), inertia, CFG)
    assert h[2] == pytest.approx(-inertia[2] * e[2] / CFG.att_time_constant_s) and h[0] == h[1] == 0.0
    big = attitude_control(np.radians([0.0, 90.0, 0.0]), np.zeros(3), inertia, CFG)
    assert big[1] == pytest.approx(-inertia[1] * np.radians(CFG.att_rate_max_deg_s))
    # already turning at the commanded rate: nothing to do
    ok = attitude_control(e, np.array([0, 0, -e[2] / CFG.att_time_constant_s]), inertia, CFG)
    assert not ok.any()
    # a drifting rate inside the error deadband is damped
    damp = attitude_control(np.zeros(3), np.radians([1.0, 0.0, 0.0]), inertia, CFG)
    assert damp[0] == pytest.approx(-inertia[0] * np.radians(1.0))


def test_translation_velocity_command_is_capped_by_tip_distance():
    tip_distance = 21.85
    tc = translation_control(np.array([-30.0, 0, 0]), np.zeros(3), np.array([-6.65, 0, 0]), np.zeros(3), I3,
                             2000.0, tip_distance, CFG)
    cap = speed_cap(tip_distance, CFG)
    assert cap == pytest.approx(tip_distance / CFG.speed_cap_time_s)
    assert np.allclose(tc.impulse_body, [2000.0 * cap, 0, 0])
    assert not tc.in_box and not tc.backing_away


def test_phase3_deadband_is_wider_than_phase2():
    args = (np.array([-30.0, 0, 0]), np.array([0.0, 0.02, 0.0]), np.array([-30.0, 0, 0]), np.zeros(3), I3, 2000.0, 24.0)
    p3 = translation_control(*args, CFG, "phase3")
    p2 = translation_control(*args, CFG, "phase2")
    assert p3.in_box and not p3.impulse_body.any()
    assert p2.impulse_body[1] == pytest.approx(-2000.0 * 0.02)


def test_goal_velocity_is_matched_and_contact_floor_applies():
    gv = np.array([0.0, 0.1, 0.0])
    tc = translation_control(np.zeros(3), np.zeros(3), np.zeros(3), gv, I3, 2000.0, 5.0, CFG)
    assert np.allclose(tc.impulse_body, 2000.0 * gv)
    fin = translation_control(np.zeros(3), np.zeros(3), np.array([0.2, 0, 0]), np.zeros(3), I3, 2000.0, 0.3, CFG,
                              final_approach=True)
    assert fin.dv_body[0] == pytest.approx(CFG.contact_speed_mps)


def test_backaway():
    assert needs_backaway(1.0, 1.5, CFG) and not needs_backaway(0.5, 1.5, CFG)
    tc = translation_control(np.array([-8.0, 0, 0]), np.zeros(3), np.array([-6.0, 0, 0]), np.zeros(3), I3, 2000.0,
                             2.0, CFG, backaway_dir=np.array([-1.0, 0, 0]))
    assert tc.backing_away and tc.dv_body[0] == pytest.approx(-CFG.backaway_speed_mps)


def test_config_schema_refuses_bad_values():
    assert build(GuidanceConfig, {"att_deadband_deg": 2.0}).att_deadband_deg == 2.0
    with pytest.raises(ConfigError, match="att_deadband_deg"):
        build(GuidanceConfig, {"att_deadband_deg": -1.0})
    with pytest.raises(ConfigError, match="misalign_full_deg"):
        build(GuidanceConfig, {"misalign_start_deg": 50.0, "misalign_full_deg": 40.0})
    with pytest.raises(ConfigError, match="unknown"):
        build(GuidanceConfig, {"nope": 1})
    assert all(doc for _, doc, _ in field_docs(GuidanceConfig))  # every leaf, the vehicle model's included


def test_aid_loss_backaway_threshold_range_and_disable():
    n, r = CFG.aid_loss_backaway_cycles, CFG.aid_loss_backaway_range_m
    assert not aid_loss_backaway(n - 1, 0.5 * r, CFG)
    assert aid_loss_backaway(n, 0.5 * r, CFG) and aid_loss_backaway(10 * n, 0.5 * r, CFG)
    assert not aid_loss_backaway(10 * n, 1.01 * r, CFG)
    assert not aid_loss_backaway(10 * n, 0.5 * r, dataclasses.replace(CFG, aid_loss_backaway_cycles=0))

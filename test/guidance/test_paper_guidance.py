"""PaperGuidance: bad input holds, invalid measurements still answer, phase2 keeps the last attitude, closed loop."""
import numpy as np
import pytest
from guidance_harness import PerfectEstimates, run

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common.geometry import Geometry, thruster_layout
from avrd_common.types import AttitudeEstimate, ImuSample, NavMeasurement, PositionEstimate
from avrd_guidance.config import GuidanceConfig
from avrd_guidance.core.guidance import PaperGuidance

GEOM = Geometry()
FACING = qt.from_ypr_deg(180.0, 0.0, 0.0)


def _inputs(pos=(-30.0, 0.0, 0.0), vel=(0.0, 0.0, 0.0), q_t=FACING, valid=True):
    state = np.concatenate([pos, vel]).astype(float)
    p = PositionEstimate(0, 0.1, state, np.diag([1.0, 0.1, 0.1, 0.01, 0.01, 0.01]))
    a = AttitudeEstimate(0, 0.1, np.concatenate([q_t, np.zeros(3)]), np.eye(7) * 1e-4)
    imu = ImuSample(0.1, qt.IDENTITY.copy(), np.zeros(3))
    m = NavMeasurement(0, 0.1, valid, target_attitude=np.asarray(q_t, dtype=float).copy(), imu=imu)
    return p, a, m


def _guidance(profile="phase3"):
    return PaperGuidance(GuidanceConfig(), profile, thruster_layout(), GEOM)


def test_answers_with_status_and_lens():
    cmd, status = _guidance().step(0, 0.7333, *_inputs())
    assert cmd.hold_reason == "" and cmd.lens == "long" and cmd.durations.shape == (14,)
    assert cmd.durations[0] > 0.0  # closing on the axis: thruster 1 (+x)
    for key in ("mode", "goal", "standoff_m", "sigma_margin_m", "misalign_allowance_m", "errors_deg"):
        assert key in status
    assert status["anticipation_s"] == pytest.approx(0.2 * 30.0, rel=0.01)
    near, _ = _guidance().step(0, 0.7333, *_inputs(pos=(-12.0, 0.0, 0.0)))
    assert near.lens == "short"


DAMAGES = ["nan_state", "nan_cov", "non_pd_cov", "asym_cov", "no_att", "bad_att_cov", "no_imu"]


@pytest.mark.parametrize("damage", DAMAGES)
def test_bad_input_holds(damage):
    p, a, m = _inputs()
    if damage == "nan_state":
        p.state[2] = np.nan
    elif damage == "nan_cov":
        p.cov[0, 0] = np.nan
    elif damage == "non_pd_cov":
        p.cov[1, 1] = -1.0
    elif damage == "asym_cov":
        p.cov[0, 1] = 0.5
    elif damage == "no_att":
        a = None
    elif damage == "bad_att_cov":
        a.cov = np.zeros((7, 7))
    elif damage == "no_imu":
        m.imu = None
    cmd, status = _guidance().step(0, 0.7333, p, a, m)
    assert cmd.hold_reason and status["hold_reason"] == cmd.hold_reason and status["mode"] == "hold"
    assert not cmd.durations.any()


def test_invalid_measurement_still_answers_phase3():
    p, a, m = _inputs(valid=False)
    m.target_attitude[:] = np.nan
    cmd, status = _guidance().step(0, 0.7333, p, a, m)
    assert cmd.hold_reason == "" and cmd.durations.any() and status["measurement_valid"] is False


def test_phase2_keeps_the_last_valid_attitude():
    q_off = qt.from_ypr_deg(150.0, 0.0, 0.0)  # axis 30° off: the goal moves sideways
    g = _guidance("phase2")
    p, _, m = _inputs(q_t=q_off)
    cmd1, s1 = g.step(0, 0.7333, p, None, m)
    p2, _, m2 = _inputs(valid=False)
    m2.target_attitude = np.full(4, np.nan)
    cmd2, s2 = g.step(1, 0.7333, p2, None, m2)
    assert cmd2.hold_reason == "" and s2["anticipation_s"] == 0.0
    assert np.allclose(s1["setgol_goal"], s2["setgol_goal"])
    assert not np.allclose(s2["setgol_goal"][1:], 0.0)  # the kept attitude is q_off, not the invalid one
    never = _guidance("phase2")
    _, _, m4 = _inputs(valid=False)
    m4.target_attitude = np.full(4, np.nan)
    cmd4, _ = never.step(0, 0.7333, p2, None, m4)
    assert cmd4.hold_reason and not cmd4.durations.any()


def test_guidance_books_its_fuel():
    g = _guidance()
    m0 = g.mass
    cmd, _ = g.step(0, 0.7333, *_inputs())
    assert m0 - g.mass == pytest.approx(c.FUEL_PER_IMPULSE * float(thruster_layout().forces @ cmd.durations))


def test_profile_is_checked():
    with pytest.raises(ValueError):
        PaperGuidance(GuidanceConfig(), "phase4", thruster_layout(), GEOM)  # type: ignore[arg-type]


def test_phase3_docks_from_300_m_with_1000_deg_h_tumble_on_perfect_estimates():
    layout = thruster_layout()
    pe = PerfectEstimates(_guidance())
    res = run(pe.step, layout, GEOM, np.array([-300.0, 0.0, 0.0]), FACING, (0.0, 1000.0, 0.0),
              t_max=c.TIME_LIMIT, on_epoch=pe.on_epoch)
    assert res.docked and not res.crashed and res.contact_speed < 0.12 and res.durations_ok
    assert any(s["anticipation_s"] > 10.0 for s in pe.statuses)


@pytest.mark.parametrize("axis", [1, 2])
def test_phase2_docks_misaligned_at_1000_and_has_no_chance_at_2000(axis):
    """The old system (§IV, §V.A, Table IV-2): it headed for the instantaneous port position, so at 1000 deg/h
    it docked but rarely better than 15° misaligned; at 2000 deg/h it had no chance within 280 s. Phase 3
    docks well aligned at both rates. Perfect position estimates and raw (true) attitude measurements."""
    start = np.array([-50.0, 0.0, 0.0])
    layout2 = thruster_layout(side_thrust=c.SIDE_THRUST_PHASE2)
    for rate_deg_h, old_docks in ((1000.0, True), (2000.0, False)):
        rate = np.zeros(3)
        rate[axis] = rate_deg_h
        pe2 = PerfectEstimates(PaperGuidance(GuidanceConfig(), "phase2", layout2, GEOM), drop_attitude=True)
        res2 = run(pe2.step, layout2, GEOM, start, FACING, tuple(rate), t_max=c.TIME_LIMIT, on_epoch=pe2.on_epoch)
        pe3 = PerfectEstimates(_guidance())
        res3 = run(pe3.step, thruster_layout(), GEOM, start, FACING, tuple(rate), t_max=c.TIME_LIMIT,
                   on_epoch=pe3.on_epoch)
        assert res3.docked and res3.misalignment_deg < 10.0
        assert res2.docked == old_docks and not res2.crashed
        if old_docks:
            assert res2.misalignment_deg > 15.0 > res3.misalignment_deg
        assert all(s["misalign_allowance_m"] == 0.0 for s in pe2.statuses if s["mode"] != "hold")


def test_blind_close_in_backs_away_after_the_dead_reckoning_limit():
    """Safety rule: a long spell without the aid close to the target backs away (campaign crash fix)."""
    cfg = GuidanceConfig()
    g = _guidance()
    n = cfg.aid_loss_backaway_cycles
    for cycle in range(n - 1):
        _, status = g.step(cycle, 0.7333, *_inputs(pos=(-8.0, 0.0, 0.0), valid=False))
        assert status["mode"] != "backaway" and status["aid_lost_cycles"] == cycle + 1
    _, status = g.step(n - 1, 0.7333, *_inputs(pos=(-8.0, 0.0, 0.0), valid=False))
    assert status["mode"] == "backaway" and status["aid_lost_cycles"] == n
    assert status["dv_body"][0] < 0.0  # radially away from the target (chase +x points at it)
    # the aid seen again: the count restarts and the approach resumes
    _, status = g.step(n, 0.7333, *_inputs(pos=(-8.0, 0.0, 0.0), valid=True))
    assert status["mode"] != "backaway" and status["aid_lost_cycles"] == 0
    # far out the blind spell does not force a back-away (dead reckoning is safe there)
    far = _guidance()
    for cycle in range(n + 2):
        _, status = far.step(cycle, 0.7333, *_inputs(pos=(-30.0, 0.0, 0.0), valid=False))
    assert status["mode"] != "backaway"
    # disabled with 0 cycles
    off = PaperGuidance(GuidanceConfig(aid_loss_backaway_cycles=0), "phase3", thruster_layout(), GEOM)
    for cycle in range(n + 2):
        _, status = off.step(cycle, 0.7333, *_inputs(pos=(-8.0, 0.0, 0.0), valid=False))
    assert status["mode"] != "backaway"

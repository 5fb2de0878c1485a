"""PaperGuidance: bad input holds, invalid measurements still answer, phase2 keeps the last attitude, closed loop."""
import numpy as np
import pytest
from guidance_harness import PerfectEstimates, guidance_config, run

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common.geometry import Geometry, thruster_layout
from avrd_common.types import AttitudeEstimate, GuidanceInput, ImuSample, NavMeasurement, PositionEstimate
from avrd_guidance.config import GuidanceConfig
from avrd_guidance.core.guidance import PaperGuidance

GEOM = Geometry()
FACING = qt.from_ypr_deg(180.0, 0.0, 0.0)


T_CMD = 0.1 - c.MEASUREMENT_OFFSET + c.COMMAND_OFFSET  # command time of a measurement at t = 0.1 s (0.7333 s)


def _inputs(pos=(-30.0, 0.0, 0.0), vel=(0.0, 0.0, 0.0), q_t=FACING, valid=True, cycle=0):
    state = np.concatenate([pos, vel]).astype(float)
    p = PositionEstimate(cycle, 0.1, state, np.diag([1.0, 0.1, 0.1, 0.01, 0.01, 0.01]))
    a = AttitudeEstimate(cycle, 0.1, np.concatenate([q_t, np.zeros(3)]), np.eye(7) * 1e-4)
    imu = ImuSample(0.1, qt.IDENTITY.copy(), np.zeros(3))
    m = NavMeasurement(cycle, 0.1, valid, target_attitude=np.asarray(q_t, dtype=float).copy(), imu=imu)
    return p, a, m


def _step(g, p, a, m):
    """One guidance cycle: (command, status) for position estimate p, attitude estimate a, measurement m."""
    out = g.step(GuidanceInput(measurement=m, position=p, attitude=a))
    return out.command, out.status


def _guidance(profile="phase3", config=None):
    return PaperGuidance(guidance_config(config), profile, GEOM)


def test_answers_with_status_and_lens():
    cmd, status = _step(_guidance(), *_inputs())
    assert cmd.hold_reason == "" and cmd.lens == "long" and cmd.durations.shape == (14,)
    assert cmd.durations[0] > 0.0  # closing on the axis: thruster 1 (+x)
    assert cmd.cycle == status.cycle == 0 and cmd.t == status.t == pytest.approx(T_CMD, abs=1e-12)
    assert status.mode == cmd.mode != "hold" and status.profile == "phase3" and status.hold_reason == ""
    for name in ("goal", "standoff_m", "sigma_margin_m", "misalign_allowance_m", "rpy_errors"):
        assert np.all(np.isfinite(getattr(status, name))), name
    assert status.anticipation_s == pytest.approx(0.2 * 30.0, rel=0.01)
    near, _ = _step(_guidance(), *_inputs(pos=(-12.0, 0.0, 0.0)))
    assert near.lens == "short"


DAMAGES = ["nan_state", "nan_cov", "non_pd_cov", "asym_cov", "no_imu"]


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
    elif damage == "no_imu":
        m.imu = None
    cmd, status = _step(_guidance(), p, a, m)
    assert cmd.hold_reason and status.hold_reason == cmd.hold_reason and status.mode == "hold"
    assert not cmd.durations.any()


def test_invalid_measurement_still_answers_phase3():
    p, a, m = _inputs(valid=False)
    m.target_attitude[:] = np.nan
    cmd, status = _step(_guidance(), p, a, m)
    assert cmd.hold_reason == "" and cmd.durations.any() and status.measurement_valid is False


UNKNOWN_ATTITUDE = ["no_att", "bad_att_cov", "not_converged", "nan_att"]


@pytest.mark.parametrize("damage", UNKNOWN_ATTITUDE)
def test_an_unknown_target_attitude_acquires_and_never_closes(damage):
    """No usable attitude estimate: guidance never plans on it; it acquires (standoff, camera on the target)."""
    p, a, m = _inputs(pos=(-40.0, 1.0, 0.5))
    if damage == "no_att":
        a = None
    elif damage == "bad_att_cov":
        a.cov = np.zeros((7, 7))
    elif damage == "not_converged":
        a.valid, a.reason = False, "not converged"
    else:
        a.state[0] = np.nan
    cmd, status = _step(_guidance(), p, a, m)
    assert status.mode == cmd.mode == "acquire" and status.hold_reason  # why it cannot approach
    assert np.linalg.norm(status.goal) >= np.linalg.norm(p.state[:3]) - 1e-9  # never closer than now
    assert np.all(np.isfinite(cmd.durations))


def test_phase2_keeps_the_last_valid_attitude():
    q_off = qt.from_ypr_deg(150.0, 0.0, 0.0)  # axis 30° off: the goal moves sideways
    g = _guidance("phase2")
    p, _, m = _inputs(q_t=q_off)
    cmd1, s1 = _step(g, p, None, m)
    p2, _, m2 = _inputs(valid=False, cycle=1)
    m2.target_attitude = np.full(4, np.nan)
    cmd2, s2 = _step(g, p2, None, m2)
    assert cmd2.hold_reason == "" and s2.anticipation_s == 0.0
    assert np.allclose(s1.setgol_goal, s2.setgol_goal)
    assert not np.allclose(s2.setgol_goal[1:], 0.0)  # the kept attitude is q_off, not the invalid one
    never = _guidance("phase2")
    _, _, m4 = _inputs(valid=False)
    m4.target_attitude = np.full(4, np.nan)
    cmd4, s4 = _step(never, p2, None, m4)
    assert s4.mode == "acquire" and "no valid target attitude" in s4.hold_reason


def test_guidance_books_its_fuel():
    g = _guidance()
    m0 = g.mass
    cmd, status = _step(g, *_inputs())
    assert status.mass_kg == g.mass
    assert m0 - g.mass == pytest.approx(c.FUEL_PER_IMPULSE * float(thruster_layout().forces @ cmd.durations))


def test_profile_is_checked():
    with pytest.raises(ValueError):
        PaperGuidance(guidance_config(), "phase4", GEOM)  # type: ignore[arg-type]


def test_phase3_docks_from_300_m_with_1000_deg_h_tumble_on_perfect_estimates():
    layout = thruster_layout()
    pe = PerfectEstimates(_guidance())
    res = run(pe.step, layout, GEOM, np.array([-300.0, 0.0, 0.0]), FACING, (0.0, 1000.0, 0.0),
              t_max=c.TIME_LIMIT, on_epoch=pe.on_epoch)
    assert res.docked and not res.crashed and res.contact_speed < 0.12 and res.durations_ok
    assert any(s.anticipation_s > 10.0 for s in pe.statuses)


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
        cfg2 = guidance_config(side_thrust=c.SIDE_THRUST_PHASE2)
        assert np.array_equal(cfg2.vehicle.layout().forces, layout2.forces)  # guidance knows the flown thrust
        pe2 = PerfectEstimates(PaperGuidance(cfg2, "phase2", GEOM), drop_attitude=True)
        res2 = run(pe2.step, layout2, GEOM, start, FACING, tuple(rate), t_max=c.TIME_LIMIT, on_epoch=pe2.on_epoch)
        pe3 = PerfectEstimates(_guidance())
        res3 = run(pe3.step, thruster_layout(), GEOM, start, FACING, tuple(rate), t_max=c.TIME_LIMIT,
                   on_epoch=pe3.on_epoch)
        assert res3.docked and res3.misalignment_deg < 10.0
        assert res2.docked == old_docks and not res2.crashed
        if old_docks:
            assert res2.misalignment_deg > 15.0 > res3.misalignment_deg
        assert all(s.misalign_allowance_m == 0.0 for s in pe2.statuses if s.mode != "hold")


def test_blind_close_in_backs_away_after_the_dead_reckoning_limit():
    """Safety rule: a long spell without the aid close to the target backs away (campaign crash fix)."""
    cfg = GuidanceConfig()
    g = _guidance()
    n = cfg.aid_loss_backaway_cycles
    for cycle in range(n - 1):
        _, status = _step(g, *_inputs(pos=(-8.0, 0.0, 0.0), valid=False, cycle=cycle))
        assert status.mode != "backaway" and status.aid_lost_cycles == cycle + 1
    _, status = _step(g, *_inputs(pos=(-8.0, 0.0, 0.0), valid=False, cycle=n - 1))
    assert status.mode == "backaway" and status.aid_lost_cycles == n
    assert status.dv_body[0] < 0.0  # radially away from the target (chase +x points at it)
    # the aid seen again: the count restarts and the approach resumes
    _, status = _step(g, *_inputs(pos=(-8.0, 0.0, 0.0), valid=True, cycle=n))
    assert status.mode != "backaway" and status.aid_lost_cycles == 0
    # far out the blind spell does not force a back-away (dead reckoning is safe there)
    far = _guidance()
    for cycle in range(n + 2):
        _, status = _step(far, *_inputs(pos=(-30.0, 0.0, 0.0), valid=False, cycle=cycle))
    assert status.mode != "backaway"
    # disabled with 0 cycles
    off = _guidance(config=GuidanceConfig(aid_loss_backaway_cycles=0))
    for cycle in range(n + 2):
        _, status = _step(off, *_inputs(pos=(-8.0, 0.0, 0.0), valid=False, cycle=cycle))
    assert status.mode != "backaway"


def test_vehicle_model_must_be_resolved():
    """Mass and thrust come from guidance.vehicle, which the scenario layer fills (None = the chase's)."""
    with pytest.raises(ValueError, match="not resolved"):
        PaperGuidance(GuidanceConfig(), "phase3", GEOM)
    g = _guidance(config=GuidanceConfig(), profile="phase2")
    assert g.mass == c.EMPTY_MASS + c.INITIAL_FUEL
    assert np.array_equal(g.layout.forces, thruster_layout().forces)
    light = PaperGuidance(guidance_config(mass=1900.0, side_thrust=c.SIDE_THRUST_PHASE2), "phase3", GEOM)
    assert light.mass == 1900.0 and np.array_equal(light.layout.forces, thruster_layout(c.SIDE_THRUST_PHASE2).forces)


def test_command_time_and_cycle_come_from_the_measurement():
    p, a, m = _inputs(cycle=7)
    m.t = 7 * c.CYCLE_DT + c.MEASUREMENT_OFFSET  # the 4th flash of cycle 7
    p.t = a.t = m.t
    cmd, status = _step(_guidance(), p, a, m)
    assert cmd.cycle == status.cycle == 7
    assert cmd.t == status.t == pytest.approx(7 * c.CYCLE_DT + c.COMMAND_OFFSET, abs=1e-12)
    with pytest.raises(ValueError):
        _guidance().step(GuidanceInput(measurement=m, attitude=a))  # no position estimate


def test_reset_is_the_same_run_again():
    g = _guidance()

    def run():
        out = [_step(g, *_inputs(pos=(-8.0, 0.0, 0.0), valid=k % 3 != 2, cycle=k)) for k in range(6)]
        return out, g.mass

    first, mass = run()
    assert mass < c.EMPTY_MASS + c.INITIAL_FUEL
    g.reset()
    assert g.mass == c.EMPTY_MASS + c.INITIAL_FUEL
    again, mass2 = run()
    assert mass2 == mass
    for (c1, s1), (c2, s2) in zip(first, again, strict=True):
        assert np.array_equal(c1.durations, c2.durations) and s1.mode == s2.mode
        assert s1.aid_lost_cycles == s2.aid_lost_cycles


def test_make_guidance_picks_the_mode_and_profile():
    from avrd_guidance.core.oracle import OracleGuidance
    from avrd_guidance.stage import make_guidance

    cfg = guidance_config()
    paper = make_guidance(cfg, "paper", "phase2")
    assert isinstance(paper, PaperGuidance) and paper.profile == "phase2" and paper.config is cfg
    assert isinstance(make_guidance(cfg, "oracle", "phase3"), OracleGuidance)


def test_phase3_with_whole_interval_firing_docks_from_300_m_on_perfect_estimates():
    """The faithful Phase 3 (SELECT/TABLE2 on/off for whole intervals) with perfect estimates, 1000 deg/h: docks,
    on whole quanta only, touching at about one axial quantum."""
    cfg = GuidanceConfig(allocation="table2")
    pe = PerfectEstimates(_guidance(config=cfg))
    res = run(pe.step, thruster_layout(), GEOM, np.array([-300.0, 0.0, 0.0]), FACING, (0.0, 1000.0, 0.0),
              t_max=c.TIME_LIMIT, on_epoch=pe.on_epoch)
    assert res.docked and not res.crashed and res.durations_ok, res
    assert res.contact_speed < 0.25
    assert all(s.fuel_translation_kg >= 0.0 and s.fuel_attitude_kg >= 0.0 for s in pe.statuses)
    assert sum(s.fuel_attitude_kg for s in pe.statuses) > 0.0


@pytest.mark.parametrize("start, close_to, expected", [(-290.0, 60.0, 60.0), (-40.0, 60.0, 40.0),
                                                         (-290.0, 0.0, 290.0), (-290.0, 10.0, 25.0)])
def test_acquisition_closes_to_its_range_only_when_asked(start, close_to, expected):
    """``acquire_close_to_m`` (modern): while the attitude is unknown the goal is on the line of sight at that range,
    never nearer than ``acquire_standoff_m`` (25 m) nor farther than now; 0 holds where the chase is."""
    p, a, m = _inputs(pos=(start, 0.0, 0.0))
    a.valid, a.reason = False, "not converged"
    cmd, status = _step(_guidance(config=GuidanceConfig(allocation="modern", acquire_close_to_m=close_to)), p, a, m)
    assert status.mode == "acquire"
    assert np.linalg.norm(status.goal) == pytest.approx(expected)
    if expected < -start:  # closing: the +x thruster pushes toward the target
        assert cmd.durations[0] > 0.0

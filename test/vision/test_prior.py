"""The pose prior from the filters' estimates, and the joint choice among pose solutions it drives."""
from __future__ import annotations

import numpy as np
import pytest

from avrd_common import quaternion as qt
from avrd_common.geometry import Geometry
from avrd_common.types import AttitudeEstimate, PositionEstimate
from avrd_vision.core.interpretation.choice import FAR_D2, choose
from avrd_vision.core.interpretation.result import Interpretation, PosePrior
from avrd_vision.prior import (
    MAX_POSITION_SIGMA_M,
    THRUST_IGNORANCE_M,
    predicted_attitude,
    predicted_position,
)

INERTIA = (1.0e5, 1.0e5, 2.0e4)


def _pos(t=1.0, x=(-30.0, 1.0, 0.5, 0.1, 0.0, -0.02), sigma=0.1, valid=True) -> PositionEstimate:
    return PositionEstimate(cycle=0, t=t, state=np.asarray(x, float), cov=np.eye(6) * sigma**2, valid=valid)


def _att(t=1.0, q=qt.IDENTITY, L=(0.0, 0.0, 0.0), sigma=0.01, valid=True) -> AttitudeEstimate:
    return AttitudeEstimate(cycle=0, t=t, state=np.concatenate([q, L]), cov=np.eye(7) * sigma**2, valid=valid)


def test_the_position_prediction_carries_the_state_and_covariance_forward():
    est = _pos()
    r, p = predicted_position(est, 2.0)
    assert np.allclose(r, [-29.9, 1.0, 0.48])
    assert np.allclose(p, np.eye(3) * (0.01 + 0.01 + THRUST_IGNORANCE_M**2))  # P_rr + Δt² P_vv + thrust
    assert predicted_position(_pos(valid=False), 2.0) is None
    assert predicted_position(_pos(sigma=MAX_POSITION_SIGMA_M * 1.5), 2.0) is None  # cannot discriminate


def test_the_attitude_prediction_turns_with_the_estimated_momentum_and_is_refused_when_not_valid():
    q, p = predicted_attitude(_att(), 1.0, INERTIA)
    assert np.allclose(q, qt.IDENTITY) and np.allclose(p, np.eye(3) * 4e-4)  # rotation vector = 2 × vector part
    spin = np.array([0.0, 0.0, 2.0e4 * np.radians(1.0)])  # 1 deg/s about body z
    q2, p2 = predicted_attitude(_att(L=spin), 11.0, INERTIA)
    assert qt.angle_between_deg(q2, qt.IDENTITY) == pytest.approx(10.0, rel=1e-3)
    assert np.all(np.linalg.eigvalsh(p2 - p) >= -1e-15)  # the momentum's uncertainty adds
    assert predicted_attitude(_att(valid=False), 2.0, INERTIA) is None  # not converged: no prior
    assert predicted_attitude(_att(sigma=0.5), 2.0, INERTIA) is None  # uninformative


def _solution(x, q) -> Interpretation:
    return Interpretation(True, "", np.asarray(x, float), np.asarray(q, float), 0.1, 2)


def test_the_joint_choice_takes_the_branch_both_filters_predict():
    """Two exact solutions 70° and 5 m apart: the one near the predicted position and attitude is taken, even when
    the attitude prediction alone is weak (what the position term is for)."""
    true = _solution((-25.0, 0.0, 1.0), qt.from_ypr_deg(5.0, 0.0, 0.0))
    mirror = _solution((-24.0, 4.9, 1.0), qt.from_ypr_deg(75.0, 0.0, 0.0))
    weak = PosePrior(qt.from_ypr_deg(40.0, 0.0, 0.0), np.eye(3) * np.radians(30.0) ** 2,
                     np.array([-25.1, 0.1, 1.0]), np.eye(3) * 0.2**2)
    for order in ([true, mirror], [mirror, true]):
        chosen = choose(list(order), None, 10.0, np.eye(3), Geometry(), weak)
        assert chosen.valid and chosen is true and chosen.candidates == 2


def test_an_undecided_prior_is_ambiguous_and_a_solution_far_from_every_prior_is_invalid():
    a = _solution((-25.0, 0.0, 1.0), qt.from_ypr_deg(5.0, 0.0, 0.0))
    b = _solution((-25.0, 0.1, 1.0), qt.from_ypr_deg(-5.0, 0.0, 0.0))
    loose = PosePrior(qt.IDENTITY, np.eye(3) * np.radians(20.0) ** 2, np.array([-25.0, 0.05, 1.0]), np.eye(3))
    undecided = choose([a, b], None, 10.0, np.eye(3), Geometry(), loose)
    assert not undecided.valid and "ambiguous" in undecided.reason
    tight_elsewhere = PosePrior(qt.from_ypr_deg(90.0, 0.0, 0.0), np.eye(3) * np.radians(2.0) ** 2,
                                np.array([-20.0, 5.0, 1.0]), np.eye(3) * 0.1**2)
    far = choose([a], None, 10.0, np.eye(3), Geometry(), tight_elsewhere)
    assert not far.valid and far.reason.startswith("far from the predicted pose") and far.prior_d2 > 2 * FAR_D2

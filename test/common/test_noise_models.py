"""Eq [19]-[20] and [30]-[33] against hand-computed numbers at the Table IV-1 ranges."""
from __future__ import annotations

import numpy as np
import pytest

from avrd_common.noise_models import attitude_cov, attitude_variance, position_cov, position_variances
from avrd_common.quaternion import dcm, from_ypr_deg

# (range, V1, V2 with c = 0.016, v) worked by hand: V1 = 8e-7 (r-5)^4 + .005, V2 = 7.36e-7 r^3 + .016,
# v = 1.129e-9 r^3 + 1e-4
HAND = [
    (10, 8e-7 * 625 + 0.005, 7.36e-7 * 1000 + 0.016, 1.129e-6 + 1e-4),
    (25, 8e-7 * 160000 + 0.005, 7.36e-7 * 15625 + 0.016, 1.129e-9 * 15625 + 1e-4),
    (50, 8e-7 * 4100625 + 0.005, 7.36e-7 * 125000 + 0.016, 1.129e-9 * 125000 + 1e-4),
    (100, 8e-7 * 81450625 + 0.005, 0.736 + 0.016, 1.129e-3 + 1e-4),
    (286, 4987.8716168 + 0.005, 17.21773082 + 0.016, 0.02641144 + 1e-4),
]


@pytest.mark.parametrize("r, v1, v2, v", HAND)
def test_variances(r, v1, v2, v):
    got1, got2 = position_variances(r)
    assert got1 == pytest.approx(v1, rel=1e-6)
    assert got2 == pytest.approx(v2, rel=1e-6)
    assert attitude_variance(r) == pytest.approx(v, rel=1e-5)
    np.testing.assert_allclose(np.diag(attitude_cov(r)), [v, v, v, v / 100], rtol=1e-5)


def test_yz_constant_configurable():
    assert position_variances(10, 0.0016)[1] == pytest.approx(7.36e-4 + 0.0016)


def test_position_cov_rotated_into_primary():
    q_c = from_ypr_deg(30.0, 20.0, 10.0)
    r = position_cov(100.0, q_c)
    v1, v2 = position_variances(100.0)
    x_body_in_primary = dcm(q_c)[0]  # first row of A_c = chase x in primary
    assert x_body_in_primary @ r @ x_body_in_primary == pytest.approx(v1)
    np.testing.assert_allclose(np.linalg.eigvalsh(r), sorted([v1, v2, v2]))
    np.testing.assert_allclose(r, r.T)
    assert not np.allclose(r, np.diag(np.diag(r)))  # correlated in the primary frame


def test_the_attitude_v_reading_and_the_named_models():
    """v on the error quaternion (ATMCOV as listed) or read as the angle's variance: a factor 4 on R, and the
    rotation variance (what the pose prior adds) is 4× the quaternion component's in both."""
    from avrd_common.noise_models import NOISE_MODELS, noise_model

    listed, angle = noise_model("paper"), noise_model("paper_angle")
    v = listed.curves("long").attitude_variance(50.0)
    assert listed.attitude_cov(50.0, "long")[0, 0] == pytest.approx(v)
    assert angle.attitude_cov(50.0, "long")[0, 0] == pytest.approx(v / 4)
    assert angle.rotation_variance(50.0, "long") == pytest.approx(v) == listed.rotation_variance(50.0, "long") / 4
    assert set(NOISE_MODELS) == {"paper", "paper_angle", "paper_old", "table", "modern"}
    with pytest.raises(ValueError, match="known"):
        noise_model("hdtv")


def test_the_table_model_is_table_iv_1_at_its_ranges_and_log_log_between():
    from avrd_common.noise_models import TABLE_IV_1, noise_model

    table = noise_model("table")
    for r, (x, yz, att) in TABLE_IV_1.items():
        v1, v2 = table.curves("short").position_variances(r)
        assert (v1, v2) == pytest.approx((x * x, yz * yz))
        assert np.degrees(np.sqrt(table.rotation_variance(r, "long"))) == pytest.approx(att)
    mid = np.sqrt(table.curves("long").position_variances(np.sqrt(100.0 * 286.0))[0])
    assert mid == pytest.approx(np.sqrt(9.80 * 117.0))  # geometric mean of the neighbours
    assert table.curves("long").position_variances(1000.0) == table.curves("long").position_variances(286.0)


def test_the_modern_model_carries_its_fitted_centroid_noise():
    from avrd_common.noise_models import CentroidNoise, noise_model

    m = noise_model("modern")
    for lens in ("long", "short"):
        c = m.centroid(lens)
        assert isinstance(c, CentroidNoise) and len(c.ranges_m) >= 2
        assert all(0.005 < s < 0.5 for s in c.sigma_px)
    c = CentroidNoise((10.0, 100.0), (0.1, 0.2))
    assert c.at(1.0) == 0.1 and c.at(1e4) == 0.2 and c.at(np.sqrt(1000.0)) == pytest.approx(0.15)


def test_the_old_systems_r_has_equal_axes_scaled_to_its_camera():
    from avrd_common.noise_models import LINE128_PIXEL_RATIO, noise_model

    old, new = noise_model("paper_old"), noise_model("paper")
    q = from_ypr_deg(30.0, 10.0, 0.0)
    r_old, r_new = old.position_cov(50.0, q, "long"), new.position_cov(50.0, q, "long")
    assert np.allclose(r_old, np.eye(3) * r_old[0, 0])  # equal, uncorrelated axes
    assert r_old[0, 0] == pytest.approx(LINE128_PIXEL_RATIO**2 * np.trace(r_new) / 3.0)

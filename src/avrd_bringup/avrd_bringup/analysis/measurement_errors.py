"""``./avrd measure-errors``: Table IV-1 (Measurement Errors) by Monte Carlo through the vision stage.

The report's table: docs/seed-digest.md §5.

For each range and trial (choices, the report does not say how its table was made):

* a random target attitude (uniform on SO(3)), target at the primary origin;
* the camera (at h_c on the chase) on a random direction from the aid centre, uniform in solid angle
  inside the aid's visible cone (``aid_half_angle_deg`` about the aid normal), the chase centre at
  ``range`` metres from the target centre (the r of eq [30]-[33]). It is the camera, not the chase centre,
  that must be inside the cone: h_c is 1.6 m long, up to 9° of view angle at 10 m;
* the chase boresight pointing at the aid centre, with a random roll about the boresight and a small
  random pointing error (1σ ``pointing_sigma_frac`` of the half field of view per axis);
* the lens by the 15 m rule (long beyond LENS_SWITCH_RANGE), a perfect IMU, both bodies still during
  the 0.1 s of flashes (so the motion compensation sees no drift);
* a fresh :class:`~avrd_vision.core.pipeline.VisionStage` per trial, given as prior attitude the truth rotated by
  a random error of ``prior_sigma_deg`` per axis: this stands for the attitude filter's estimate, which in closed
  loop resolves the 3-point pose ambiguity (avrd_vision.core.interpretation). With ``prior_sigma_deg=None`` there is no
  prior and the most-frontal rule chooses, as for a first measurement: with the project's lamp layout it
  picks a wrong solution in about 20-25 % of these random views, and those gross errors (tens of
  degrees, ~1 m) then dominate the attitude and position RMS. "gross_fraction" (an extra key) counts valid trials with
  an attitude error above 10°.

Errors: position error in chase axes, A_c (x̂ − x), along chase x ("x_…") and over chase y and z ("yz_…");
attitude error the rotation vector of q_true* ⊙ q_meas, per axis ("attitude_…"). Only valid measurements enter
the statistics. Two per column: ``*_sigma_*`` is the robust 1σ, 1.4826 × the median of |error| (about zero, so
biases count; equal to σ for zero-mean Gaussian errors), what Table IV-1's "1σ" is compared with; ``*_rms_*``
the RMS, which a few wrong-branch picks (``gross_fraction``) can dominate: with 200 trials one gross attitude
error of 60° at 100 m doubles it, so it is unusable to calibrate or to compare with, but it is reported.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation

from avrd_common.constants import LENS_SWITCH_RANGE
from avrd_common.geometry import Geometry
from avrd_common.noise_models import TABLE_IV_1
from avrd_common.profile import PROFILE_DEFAULTS
from avrd_common.quaternion import canonical, conj, dcm, qmul
from avrd_common.types import Lens, VisionInput
from avrd_vision.config import VisionConfig
from avrd_vision.core.interpretation.covariance import pose_covariance
from avrd_vision.core.pipeline import VisionStage
from avrd_vision.core.video_errors import VideoErrorModes
from avrd_vision.scenes import place_chase, static_cycle

PAPER = TABLE_IV_1  # range: (x m, y/z m, attitude deg) 1σ


def _rms(values: list[float]) -> float:
    return float(np.sqrt(np.mean(np.square(values)))) if len(values) else float("nan")


def _sigma(values: list[float]) -> float:
    """Robust 1σ about zero: 1.4826 · median |e| (module docstring)."""
    return float(1.482602218505602 * np.median(np.abs(values))) if len(values) else float("nan")


def measure_errors(
    camera: str = "broadcast",
    trials: int = 200,
    seed: int = 0,
    ranges: Sequence[float] = (10, 25, 50, 100, 286),
    *,
    sensor: str = "paper",
    config: VisionConfig | None = None,
    geometry: Geometry | None = None,
    pointing_sigma_frac: float = 0.15,
    prior_sigma_deg: float | None = 5.0,
    video_modes: VideoErrorModes | None = None,
) -> list[dict]:
    """Table IV-1 rows for one camera profile and sensor model (module docstring for the procedure).

    ``video_modes`` overrides the paper model's calibrated error sizes (the calibration itself uses it).
    """
    if camera not in ("broadcast", "line128"):
        raise ValueError(f"unknown camera profile {camera!r}")
    if sensor not in ("paper", "modern"):
        raise ValueError(f"unknown sensor model {sensor!r}")
    if trials < 1:
        raise ValueError("trials must be ≥ 1")
    # the harness chooses among pose solutions with an angular prior: the R a measurement carries plays no part
    # (so the modern sensor can be measured before its R is fitted)
    if config is None:  # the lenses of the profile that flies this sensor (modern: avrd_common.profile)
        lenses = {k: v for k, v in PROFILE_DEFAULTS["modern"]["vision"].items() if k.startswith("focal_")}
        config = VisionConfig(**lenses) if sensor == "modern" else VisionConfig()
    cfg = replace(config, camera=camera, sensor_model=sensor,  # type: ignore[arg-type]
                  reported_noise="paper")
    geo = geometry or Geometry()
    rows = []
    for k, range_m in enumerate(ranges):
        lens: Lens = "long" if range_m > LENS_SWITCH_RANGE else "short"
        geo_rng = np.random.default_rng(np.random.SeedSequence([seed, k, 1]))
        ex, eyz, eatt = [], [], []
        nees_px: list[float] = []
        n_valid = n_gross = 0
        for trial in range(trials):
            pipe = VisionStage(cfg, geo, seed=int(np.random.SeedSequence([seed, k, 2, trial]).generate_state(1)[0]),
                               video_modes=video_modes)
            half_fov = np.radians(min(pipe.camera(lens).half_fov_h_deg, pipe.camera(lens).half_fov_v_deg))
            x, q_c, q_t = place_chase(float(range_m), geo, half_fov, pointing_sigma_frac, geo_rng)
            cycle = static_cycle(x, q_c, q_t, lens, cycle=trial)
            if prior_sigma_deg is not None:
                wobble = Rotation.from_rotvec(np.radians(prior_sigma_deg) * geo_rng.standard_normal(3))
                pipe.measurer.set_attitude_prior(cycle.imu.t, (Rotation.from_quat(q_t) * wobble).as_quat())
            meas = pipe.step(VisionInput(cycle)).measurement
            if not meas.valid:
                continue
            n_valid += 1
            e_body = dcm(q_c) @ (meas.chase_position - x)
            ex.append(e_body[0])
            eyz.extend(e_body[1:])
            err = np.degrees(Rotation.from_quat(qmul(conj(q_t), meas.target_attitude)).as_rotvec())
            eatt.extend(err)
            gross = bool(np.linalg.norm(err) > 10.0)
            n_gross += gross
            unit = pose_covariance(x, q_t, q_c, geo, pipe.camera(lens).focal_m,
                                   pipe.camera(lens).pixel_m, 1.0)  # per px²: the geometric R's shape
            if unit is not None and not gross:
                e6 = np.concatenate([meas.chase_position - x, canonical(qmul(conj(q_t), meas.target_attitude))[:3]])
                c6 = np.zeros((6, 6))
                c6[:3, :3], c6[3:, 3:] = unit[0], unit[1][:3, :3]
                try:
                    nees_px.append(float(e6 @ np.linalg.solve(c6, e6)))
                except np.linalg.LinAlgError:
                    pass
        paper = PAPER.get(int(round(range_m)), (float("nan"),) * 3)
        rows.append(
            {
                "range_m": float(range_m),
                "x_sigma_m": _sigma(ex),
                "yz_sigma_m": _sigma(eyz),
                "attitude_sigma_deg": _sigma(eatt),
                "x_rms_m": _rms(ex),
                "yz_rms_m": _rms(eyz),
                "attitude_rms_deg": _rms(eatt),
                "valid_fraction": n_valid / trials,
                "paper_x_sigma_m": paper[0],
                "paper_yz_sigma_m": paper[1],
                "paper_attitude_sigma_deg": paper[2],
                "gross_fraction": n_gross / n_valid if n_valid else float("nan"),
                # the centroid σ that makes the errors consistent with σ² (HᵀH)⁻¹ at the true pose (6 dof)
                "centroid_sigma_px": math.sqrt(float(np.mean(nees_px)) / 6.0) if nees_px else float("nan"),
            }
        )
    return rows

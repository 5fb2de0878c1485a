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

Errors: position error in chase axes, A_c (x̂ − x): "x_sigma_m" is the RMS along chase x, "yz_sigma_m" the
RMS over chase y and z; attitude error the rotation vector of q_true* ⊙ q_meas, "attitude_sigma_deg" its
RMS per axis. RMS, not std, so biases count. Only valid measurements enter the statistics.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation

from avrd_common.constants import LENS_SWITCH_RANGE
from avrd_common.geometry import Geometry
from avrd_common.quaternion import conj, dcm, qmul
from avrd_common.types import Lens, VisionInput
from avrd_vision.config import VisionConfig
from avrd_vision.core.pipeline import VisionStage
from avrd_vision.scenes import place_chase, static_cycle

PAPER = {  # range: (x, y/z, attitude) 1σ, Table IV-1
    10: (0.141, 0.100, 0.362),
    25: (0.318, 0.0964, 0.628),
    50: (1.76, 0.303, 0.941),
    100: (9.80, 0.970, 1.85),
    286: (117.0, 6.32, 9.33),
}


def _rms(values: list[float]) -> float:
    return float(np.sqrt(np.mean(np.square(values)))) if len(values) else float("nan")


def measure_errors(
    camera: str = "broadcast",
    trials: int = 200,
    seed: int = 0,
    ranges: Sequence[float] = (10, 25, 50, 100, 286),
    *,
    config: VisionConfig | None = None,
    geometry: Geometry | None = None,
    pointing_sigma_frac: float = 0.15,
    prior_sigma_deg: float | None = 5.0,
) -> list[dict]:
    """Table IV-1 rows for one camera profile (module docstring for the procedure and the statistics)."""
    if camera not in ("broadcast", "line128"):
        raise ValueError(f"unknown camera profile {camera!r}")
    if trials < 1:
        raise ValueError("trials must be ≥ 1")
    cfg = replace(config or VisionConfig(), camera=camera)  # type: ignore[arg-type]
    geo = geometry or Geometry()
    rows = []
    for k, range_m in enumerate(ranges):
        lens: Lens = "long" if range_m > LENS_SWITCH_RANGE else "short"
        geo_rng = np.random.default_rng(np.random.SeedSequence([seed, k, 1]))
        ex, eyz, eatt = [], [], []
        n_valid = n_gross = 0
        for trial in range(trials):
            pipe = VisionStage(cfg, geo, seed=int(np.random.SeedSequence([seed, k, 2, trial]).generate_state(1)[0]))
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
            n_gross += bool(np.linalg.norm(err) > 10.0)
        paper = PAPER.get(int(round(range_m)), (float("nan"),) * 3)
        rows.append(
            {
                "range_m": float(range_m),
                "x_sigma_m": _rms(ex),
                "yz_sigma_m": _rms(eyz),
                "attitude_sigma_deg": _rms(eatt),
                "valid_fraction": n_valid / trials,
                "paper_x_sigma_m": paper[0],
                "paper_yz_sigma_m": paper[1],
                "paper_attitude_sigma_deg": paper[2],
                "gross_fraction": n_gross / n_valid if n_valid else float("nan"),
            }
        )
    return rows

"""Scenario section owned by the vision stage: camera, lenses, lamp image, centroiding, interpretation.

Validated by :func:`avrd_common.schema.build` (field metadata ``min``/``max``/``doc``).

Choices where the seed is unclear (MCR-84-502 docs/seed-digest.md §2, §8, §9):

* **Sensor**: a 2/3-inch format, 8.8 mm × 6.6 mm, for both profiles. ``broadcast`` reads it as
  640 × 480 pixels (the Phase 3 "broadcast quality" camera, ~480 active lines); ``line128`` as 170 × 128
  (the Phase 2 128-line camera). Same optics, so only the pixel pitch differs (13.75 µm against ~51.7 µm).
* **Focal lengths**: DOCK's digits (``03``/``025``, INIPAR ``FDCLEN=5``) are unreadable as a long/short pair.
  We read INIPAR's ``5`` as the long lens, **0.050 m** (full horizontal FOV 10.1°: the 2 m lamp baseline
  spans ~24 broadcast pixels at 300 m), and choose **0.0052 m** for the short lens (full horizontal FOV
  80.4°: at 2 m the visible half-width is 1.7 m, enough for the ±1 m aid under attitude excursions). The
  switch at 15 m (LENS_SWITCH_RANGE) is made by guidance; the vision stage images with ``CycleInput.lens``.
* **Lamp image**: Gaussian PSF integrated over each pixel; peak ∝ 1/range² (``lamp_peak_dn_at_1m``) with a
  floor (``lamp_min_peak_dn``) so that the far lamp stays well above the threshold at 300 m; 8-bit
  saturation at 255; read noise plus shot noise (variance ``shot_noise_gain`` × signal, DN²).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from avrd_common import constants as c
from avrd_common.schema import ConfigError

CameraProfileName = Literal["broadcast", "line128"]
SensorModelName = Literal["paper", "modern"]


@dataclass(frozen=True)
class VisionConfig:
    """Camera model, lamp image model, centroid rules and MPROVE settings (avrd_vision)."""

    camera: CameraProfileName = field(
        default="broadcast", metadata={"doc": "broadcast (640×480, Phase 3) | line128 (170×128, Phase 2)"}
    )
    sensor_model: SensorModelName = field(
        default="paper",
        metadata={"doc": "paper: the 1984 video chain's image errors, calibrated to Table IV-1 (core/video_errors.py), "
                         "with the report's R | modern: the sub-pixel camera, with its fitted R"},
    )
    reported_noise: Literal["sensor", "paper", "paper_angle", "paper_old", "table", "modern", "geometric"] = field(
        default="sensor",
        metadata={"doc": "the R attached to each measurement: the sensor model's own (sensor: the report's for "
                         "paper, the fitted curves for modern), or a named one: paper (eq [19]-[20], [30]-[33], v "
                         "on the error quaternion as listed), paper_angle (the same with v read as the angle's "
                         "variance, as Table IV-1 suggests), paper_old (the old system's: equal axes, 128-line "
                         "camera), table (Table IV-1's own σ², log-log in range), "
                         "modern (the fitted curves), geometric (σ² (HᵀH)⁻¹ of the solution's own geometry with "
                         "the modern camera's fitted centroid σ)"},
    )
    noise_range: Literal["estimated", "measured"] = field(
        default="estimated",
        metadata={"doc": "the range R's curves are evaluated at: estimated, the position filter's prediction |x̂| "
                         "(ATMCOV's r; chosen for ESTCOV's RANGE too: a measured range makes R depend on the "
                         "measurement's own error, so a short one claims a small R and pulls the filter short) | "
                         "measured, the solution's own (ATITUD's range); the measured one is used until the "
                         "filter has a valid estimate"},
    )
    imu_attitude_sigma_deg: float = field(
        default=0.01, metadata={"min": 0.0, "doc": "IMU attitude noise the geometric R includes, 1σ per axis, deg"}
    )
    clutter: bool = field(default=False, metadata={"doc": "draw a dim, textured sunlit target silhouette"})
    sensor_width_m: float = field(default=8.8e-3, metadata={"min": 1e-4, "max": 0.1, "doc": "sensor width, m"})
    sensor_height_m: float = field(default=6.6e-3, metadata={"min": 1e-4, "max": 0.1, "doc": "sensor height, m"})
    focal_long_m: float = field(
        default=0.030,
        metadata={"min": 1e-3, "max": 1.0, "doc": "long lens focal length (beyond 15 m), m: 16.7° FOV (DOCK's "
                                                  "FOLLEN=03 read as 0.03 m; the modern profile: 0.050 m, 10.1°)"},
    )
    focal_short_m: float = field(
        default=0.025,
        metadata={"min": 1e-3, "max": 1.0, "doc": "short lens focal length (inside 15 m), m: 20.0° FOV (DOCK's "
                                                  "FOLLEN=025 read as 0.025 m; the modern profile: 0.0052 m, 80.4°)"},
    )
    psf_sigma_px: float = field(default=0.8, metadata={"min": 0.3, "max": 5.0, "doc": "Gaussian PSF 1σ, pixels"})
    lamp_peak_dn_at_1m: float = field(
        default=4000.0, metadata={"min": 0.0, "doc": "lamp peak brightness at 1 m range (before saturation), DN"}
    )
    lamp_min_peak_dn: float = field(
        default=45.0, metadata={"min": 0.0, "max": 255.0, "doc": "floor of the lamp peak brightness (far lamp), DN"}
    )
    background_dn: float = field(default=8.0, metadata={"min": 0.0, "max": 200.0, "doc": "black-sky level, DN"})
    read_noise_dn: float = field(default=2.0, metadata={"min": 0.0, "max": 50.0, "doc": "read noise 1σ, DN"})
    shot_noise_gain: float = field(
        default=0.25, metadata={"min": 0.0, "max": 10.0, "doc": "shot-noise variance per DN of signal, DN"}
    )
    clutter_level_dn: float = field(
        default=30.0, metadata={"min": 0.0, "max": 200.0, "doc": "mean grey level of the sunlit silhouette, DN"}
    )
    clutter_texture_dn: float = field(
        default=6.0, metadata={"min": 0.0, "max": 100.0, "doc": "amplitude of the silhouette texture, DN"}
    )
    render_half_window_px: int = field(
        default=6, metadata={"min": 2, "max": 50, "doc": "half size of the rendered window around a spot, px"}
    )
    fov_margin_px: float = field(
        default=2.0, metadata={"min": 0.0, "max": 20.0, "doc": "a lamp nearer the image edge is out of view, px"}
    )
    threshold_dn: float = field(
        default=15.0, metadata={"min": 1.0, "max": 250.0, "doc": "minimum background-difference threshold, DN"}
    )
    threshold_sigma: float = field(
        default=6.0, metadata={"min": 1.0, "max": 50.0, "doc": "threshold in robust noise σ when that is higher"}
    )
    background_kernel_px: int = field(
        default=9, metadata={"min": 3, "max": 51, "doc": "opening kernel for the background estimate (odd), px"}
    )
    min_blob_area_px: int = field(
        default=2, metadata={"min": 1, "max": 100, "doc": "smaller components are noise, px"}
    )
    auto_exposure: bool = field(
        default=True, metadata={"doc": "auto-iris: lower the exposure when the lamp saturates (core/exposure.py)"}
    )
    max_saturated_px: int = field(
        default=12, metadata={"min": 0, "doc": "more saturated pixels in the blob make the centroid 'saturated'"}
    )
    motion_compensation: bool = field(
        default=True, metadata={"doc": "shift lamps 1 and 3 to the 4th-flash epoch using the repeated lamp 2"}
    )
    interpretation: Literal["mprove", "closed_form"] = field(
        default="mprove",
        metadata={"doc": "mprove: P3P starts refined by MPROVE, the choice among exact solutions (Phase 3) | "
                         "closed_form: ATITUD's weak-perspective branches alone, as the old system (phase2)"},
    )
    motion_model: Literal["centre_lamp", "predicted"] = field(
        default="centre_lamp",
        metadata={"doc": "centre_lamp: DOCK's shift by the repeated lamp 2's drift (the report) | predicted: each "
                         "lamp moved to the epoch with the position filter's velocity, the IMU rate and the target "
                         "rate, from a first solution (removes the range-closing bias; core/motion.py)"},
    )
    mprove_passes: int = field(default=2, metadata={"min": 0, "max": 20, "doc": "MPROVE Newton-Raphson passes"})
    mprove_max_passes: int = field(
        default=6, metadata={"min": 0, "max": 50, "doc": "extra passes while the residual exceeds newton_tol_px"}
    )
    newton_tol_px: float = field(
        default=0.05, metadata={"min": 1e-9, "max": 100.0, "doc": "MPROVE converged when the RMS residual is below, px"}
    )
    ambiguity_margin_deg: float = field(
        default=10.0,
        metadata={"min": 0.0, "max": 180.0,
                  "doc": "a pose solution is taken only if every distinct other one is this much farther from the "
                         "prior attitude (else: invalid, ambiguous), deg"},
    )
    frontal_choice: Literal["take", "refuse"] = field(
        default="take",
        metadata={"doc": "with no prior at all and two distinct pose solutions: take the most frontal one (the "
                         "report's rule) or refuse the measurement (invalid, ambiguous) until a prior can choose "
                         "(modern: the RF-held position tells mirror poses apart by where each puts the target)"},
    )
    use_prior: bool = field(
        default=True,
        metadata={"doc": "break the far-range mirror ambiguity with the last valid attitude (else: most frontal aid)"},
    )
    prior_max_age_s: float = field(
        default=10.0, metadata={"min": 0.0, "doc": "an older last attitude is not used as a prior, s"}
    )
    target_inertia_diag: tuple[float, float, float] = field(
        default=c.TARGET_INERTIA_DIAG,
        metadata={"min": 1e-9, "doc": "target inertia the pose prediction assumes (ININV⁻¹), kg·m²"},
    )
    yz_constant: float = field(
        default=0.016,
        metadata={"min": 0.0, "max": 10.0, "doc": "V2 constant of the paper R, eq [31] (text .016, listing .0016), m²"},
    )

    def validate(self, path: str) -> None:
        if self.background_kernel_px % 2 == 0:
            raise ConfigError(f"{path}.background_kernel_px", "must be odd")
        if self.mprove_max_passes < self.mprove_passes:
            raise ConfigError(f"{path}.mprove_max_passes", "must be ≥ mprove_passes")
        if self.lamp_min_peak_dn <= self.threshold_dn:
            raise ConfigError(f"{path}.lamp_min_peak_dn", "must exceed threshold_dn or a far lamp is never seen")

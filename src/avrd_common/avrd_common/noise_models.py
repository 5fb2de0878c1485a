"""The measurement-noise models: what the vision stage reports with each measurement and the filters assume.

One copy (it was written twice, under two sets of names), used by the vision stage to attach R to every
NavMeasurement and by the analyses as the reference formulas.

* **Position**, ESTCOV (432), eq [30]-[33]: V₁ = 8e-7 (r − 5)⁴ + 0.005 along the chase x axis (boresight),
  V₂ = 7.36e-7 r³ + c along y and z, R_body = diag(V₁, V₂, V₂), rotated into the primary frame with the IMU
  attitude, R = A_cᵀ R_body A_c. The constant c is 0.016 in the text and ``0016`` in both listing copies
  (docs/seed-digest.md §4.4, §9): configurable (``vision.yz_constant``), default 0.016.
* **Attitude**, ATMCOV ("403"), eq [19]-[20]: R = diag(v, v, v, v/100) with v = 1.129e-9 r³ + 1e-4, the
  text's coefficients with the listing's cube (the text prints |x|; √v in rad reproduces the attitude column
  of Table IV-1). The listing's 1.25e-9 / 0.001 are not used.

r is the range of the chase from the target centre, |x|.

Two models share these curves (:class:`NoiseModel`): ``PAPER``, the report's coefficients above, for both
lenses; and the ``modern`` model of the sub-pixel camera, whose coefficients, one set per lens, are fitted to
that camera's measured errors by ``./avrd fit-sensor-models`` and stored in ``data/noise_modern.json``.
"""
from __future__ import annotations

import json
import pathlib
from dataclasses import asdict, dataclass, field
from functools import lru_cache
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .quaternion import dcm

Vec = NDArray[np.float64]

V1_COEFF = 8e-7
"""Eq [30]: V₁ = V1_COEFF (r − V1_OFFSET_M)⁴ + V1_CONST, m²."""
V1_OFFSET_M = 5.0
V1_CONST = 0.005
V2_COEFF = 7.36e-7
"""Eq [31]: V₂ = V2_COEFF r³ + c, m²."""
V2_CONST_TEXT = 0.016
"""Eq [31]'s constant as the text prints it (the listing: .0016)."""
ATT_COEFF = 1.129e-9
"""Eq [20]: v = ATT_COEFF r³ + ATT_CONST."""
ATT_CONST = 1e-4


def position_variances(range_m: float, yz_constant: float = V2_CONST_TEXT) -> tuple[float, float]:
    """(V₁, V₂) of eq [30]-[31], m²."""
    r = float(range_m)
    return V1_COEFF * (r - V1_OFFSET_M) ** 4 + V1_CONST, V2_COEFF * r**3 + yz_constant


def position_cov_body(range_m: float, yz_constant: float = V2_CONST_TEXT) -> Vec:
    """Eq [32]: R = diag(V₁, V₂, V₂) in chase axes (x = boresight), m²."""
    v1, v2 = position_variances(range_m, yz_constant)
    return np.diag([v1, v2, v2])


def position_cov(range_m: float, chase_attitude: ArrayLike, yz_constant: float = V2_CONST_TEXT) -> Vec:
    """Eq [33]: R = A_cᵀ diag(V₁, V₂, V₂) A_c, primary frame, m² (``chase_attitude`` a unit quaternion)."""
    a_c = dcm(chase_attitude)
    return a_c.T @ position_cov_body(range_m, yz_constant) @ a_c


def attitude_variance(range_m: float) -> float:
    """v of eq [20] (corrected cube)."""
    return ATT_COEFF * float(range_m) ** 3 + ATT_CONST


def attitude_cov(range_m: float) -> Vec:
    """Eq [19]: R = diag(v, v, v, v/100) for the error quaternion q̂* ⊙ q_meas (target body frame)."""
    v = attitude_variance(range_m)
    return np.diag([v, v, v, v / 100.0])


@dataclass(frozen=True)
class NoiseCurves:
    """V₁ = a₁ (r − r₀)⁴ + c₁ (boresight), V₂ = a₂ r³ + c₂ (across), v = a₃ r³ + c₃ (attitude), SI units."""

    v1_coeff: float = V1_COEFF
    v1_offset_m: float = V1_OFFSET_M
    v1_const: float = V1_CONST
    v2_coeff: float = V2_COEFF
    v2_const: float = V2_CONST_TEXT
    att_coeff: float = ATT_COEFF
    att_const: float = ATT_CONST

    def position_variances(self, range_m: float) -> tuple[float, float]:
        r = float(range_m)
        return self.v1_coeff * (r - self.v1_offset_m) ** 4 + self.v1_const, self.v2_coeff * r**3 + self.v2_const

    def attitude_variance(self, range_m: float) -> float:
        return self.att_coeff * float(range_m) ** 3 + self.att_const


TABLE_IV_1: dict[int, tuple[float, float, float]] = {  # range m: (x m, y/z m, attitude deg) 1σ, verbatim
    10: (0.141, 0.100, 0.362),
    25: (0.318, 0.0964, 0.628),
    50: (1.76, 0.303, 0.941),
    100: (9.80, 0.970, 1.85),
    286: (117.0, 6.32, 9.33),
}
"""Table IV-1, the report's measured image-interpretation errors (docs/seed-digest.md §5)."""


@dataclass(frozen=True)
class TabulatedCurves:
    """Variances interpolated log-log in range from a table of 1σ (held beyond its ends): the ``table`` model,
    Table IV-1 itself as R. Same two methods as :class:`NoiseCurves`; the attitude's is the angle's variance."""

    ranges_m: tuple[float, ...]
    x_sigma_m: tuple[float, ...]
    yz_sigma_m: tuple[float, ...]
    attitude_sigma_rad: tuple[float, ...]

    def _sigma(self, values: tuple[float, ...], range_m: float) -> float:
        lr = np.log(np.clip(float(range_m), self.ranges_m[0], self.ranges_m[-1]))
        return float(np.exp(np.interp(lr, np.log(self.ranges_m), np.log(values))))

    def position_variances(self, range_m: float) -> tuple[float, float]:
        return self._sigma(self.x_sigma_m, range_m) ** 2, self._sigma(self.yz_sigma_m, range_m) ** 2

    def attitude_variance(self, range_m: float) -> float:
        return self._sigma(self.attitude_sigma_rad, range_m) ** 2


def _table_curves() -> TabulatedCurves:
    r = tuple(float(k) for k in sorted(TABLE_IV_1))
    col = [tuple(TABLE_IV_1[int(k)][j] for k in r) for j in range(3)]
    return TabulatedCurves(r, col[0], col[1], tuple(float(np.radians(a)) for a in col[2]))


@dataclass(frozen=True)
class CentroidNoise:
    """1σ centroid noise (pixels) of a camera per range, for the geometric R (avrd_vision interpretation
    covariance): linear in log range between the fitted ranges, constant beyond them."""

    ranges_m: tuple[float, ...]
    sigma_px: tuple[float, ...]

    def at(self, range_m: float) -> float:
        r = np.log(np.clip(float(range_m), self.ranges_m[0], self.ranges_m[-1]))
        return float(np.interp(r, np.log(np.asarray(self.ranges_m)), np.asarray(self.sigma_px, dtype=float)))


@dataclass(frozen=True)
class NoiseModel:
    """The measurement covariances a camera reports, per lens (eq [19]-[20], [30]-[33] in form)."""

    name: str
    long: NoiseCurves | TabulatedCurves = field(default_factory=NoiseCurves)
    short: NoiseCurves | TabulatedCurves = field(default_factory=NoiseCurves)
    attitude_v_is: Literal["quaternion", "angle"] = "quaternion"
    """What v of eq [20] is the variance of: ``quaternion``, each vector component of the error quaternion (ATMCOV
    as listed: R(1..3) = v, so the rotation angle's σ is 2√v), or ``angle``, the rotation angle per axis (then the
    quaternion component's is v/4). The report's Table IV-1 attitude column is √v read as an angle
    (docs/seed-digest.md §4.3, inference): the listing's filter is 2× conservative in σ against its own table."""
    centroid_long: CentroidNoise | None = None
    centroid_short: CentroidNoise | None = None
    """The fitted centroid noise per lens (modern camera only), for the geometric R."""
    isotropic: bool = False
    """Equal, uncorrelated position axes (the old system's R: Phase 3's 'unequal and correlated axes' were new)."""
    variance_scale: float = 1.0
    """Factor on every variance (the old system's camera: its pixels' size squared relative to the broadcast's)."""

    def curves(self, lens: str) -> NoiseCurves | TabulatedCurves:
        return self.short if lens == "short" else self.long

    def centroid(self, lens: str) -> CentroidNoise | None:
        return self.centroid_short if lens == "short" else self.centroid_long

    def quaternion_variance(self, range_m: float, lens: str) -> float:
        """The variance on each vector component of the error quaternion (R(1..3) of eq [19])."""
        v = self.variance_scale * self.curves(lens).attitude_variance(range_m)
        return v if self.attitude_v_is == "quaternion" else 0.25 * v

    def rotation_variance(self, range_m: float, lens: str) -> float:
        """The variance of the small rotation (rad², per axis) the measurement's attitude error is: 4× the
        quaternion component's (δq ≈ δθ/2)."""
        return 4.0 * self.quaternion_variance(range_m, lens)

    def position_cov(self, range_m: float, chase_attitude: ArrayLike, lens: str) -> Vec:
        """R = A_cᵀ diag(V₁, V₂, V₂) A_c, primary frame, m² (isotropic: the mean of the three on every axis)."""
        v1, v2 = self.curves(lens).position_variances(range_m)
        v1, v2 = self.variance_scale * v1, self.variance_scale * v2
        if self.isotropic:
            return np.eye(3) * (v1 + 2.0 * v2) / 3.0
        a_c = dcm(chase_attitude)
        return a_c.T @ np.diag([v1, v2, v2]) @ a_c

    def attitude_cov(self, range_m: float, lens: str) -> Vec:
        """R = diag(v, v, v, v/100) of the error quaternion (v: its vector components' variance)."""
        v = self.quaternion_variance(range_m, lens)
        return np.diag([v, v, v, v / 100.0])


PAPER = NoiseModel("paper")
"""The report's R (eq [19]-[20], [30]-[33]; V₂'s constant 0.016), the same for both lenses, v as listed."""
PAPER_ANGLE = NoiseModel("paper_angle", attitude_v_is="angle")
"""The report's R with eq [20]'s v read as the rotation angle's variance (the reading its Table IV-1 supports)."""
LINE128_PIXEL_RATIO = 640.0 / 170.0
"""The 128-line camera's pixel against the broadcast camera's, same sensor (avrd_vision camera PROFILES)."""
PAPER_OLD = NoiseModel("paper_old", isotropic=True, variance_scale=LINE128_PIXEL_RATIO**2)
"""The old (Phase 2) system's R, not in the report: equal, uncorrelated axes (what Phase 3 changed), each the mean
of eq [30]-[31]'s three variances, scaled by the 128-line camera's pixel size squared (its errors are in pixels).
Against the old pipeline's own measured errors (128-line camera, closed-form interpretation) it is 1-2× conservative
in σ (``./avrd measure-errors --camera line128 --set vision.interpretation=closed_form``)."""
TABLE = NoiseModel("table", _table_curves(), _table_curves(), "angle")
"""Table IV-1 itself as R (log-log in range; both lenses): what the paper sensor's errors are calibrated to."""
NOISE_MODELS = ("paper", "paper_angle", "paper_old", "table", "modern")
MODERN_FILE = pathlib.Path(__file__).resolve().parent / "data" / "noise_modern.json"
"""The fitted coefficients of the modern camera (written by ``./avrd fit-sensor-models``)."""


def save_model(model: NoiseModel, path: pathlib.Path = MODERN_FILE, provenance: dict | None = None) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    data: dict = {"name": model.name, "long": asdict(model.long), "short": asdict(model.short)}
    if model.centroid_long is not None and model.centroid_short is not None:
        data["centroid"] = {"long": asdict(model.centroid_long), "short": asdict(model.centroid_short)}
    data["provenance"] = provenance or {}
    path.write_text(json.dumps(data, indent=2) + "\n")
    noise_model.cache_clear()


@lru_cache(maxsize=4)
def noise_model(name: str) -> NoiseModel:
    """The model called ``name`` ("paper" or "modern"); ValueError for another name or a missing fit."""
    if name == "paper":
        return PAPER
    if name == "paper_angle":
        return PAPER_ANGLE
    if name == "table":
        return TABLE
    if name == "paper_old":
        return PAPER_OLD
    if name == "modern":
        if not MODERN_FILE.is_file():
            raise ValueError(f"no fitted modern noise model at {MODERN_FILE} (run ./avrd fit-sensor-models)")
        data = json.loads(MODERN_FILE.read_text())
        cen = {lens: CentroidNoise(tuple(c["ranges_m"]), tuple(c["sigma_px"]))
               for lens, c in data.get("centroid", {}).items()}
        # the fit is to the measured attitude angle: v is the angle's variance
        return NoiseModel("modern", NoiseCurves(**data["long"]), NoiseCurves(**data["short"]), "angle",
                          cen.get("long"), cen.get("short"))
    raise ValueError(f"unknown noise model {name!r} (known: {', '.join(NOISE_MODELS)})")

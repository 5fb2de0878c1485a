"""The 1984 video chain's image errors: the ``paper`` sensor model (issue: a sensor whose errors match its R).

The report's camera was a broadcast TV camera read by a video tracker (docs/seed-digest.md §0, §8); its image
interpretation errors are Table IV-1 (§5) and the filters' R, eq [19]-[20] and [30]-[33], was fitted to them.
A sub-pixel centroid on a clean rendered frame is 10–100 times better (the ``modern`` model), so this module
adds, on the image plane and through the real rendering and centroiding, the three error modes such a chain
has, each with a physical cause:

* **tracker** (per flash, per lamp image, pixels): the tracker's position noise on a spot (threshold crossing
  on a noisy, blooming tube image; quantisation to its sample grid). Independent between flashes, so it moves
  the lamps relative to each other: it is what the attitude errors come from.
* **sync** (per cycle, common to the four flashes, pixels): line-sync and deflection jitter of the camera with
  respect to the IMU's axes, the same for the few frames of one cycle; it shifts the whole pattern: a
  line-of-sight error, the chase's y/z errors.
* **scale** (per cycle, relative): scan-size (deflection amplitude) instability of the tube, which scales the
  pattern about its centre: a range error, the chase's x errors. The size is multiplied by 1/(1 + ε), ε normal,
  so that the range error it causes, R ε, is Gaussian and unbiased as the filter assumes (a normal factor on the
  size itself would give a skewed range error, biased by +σ² R: 18 % at 286 m where σ is 0.43); ε is held
  above MIN_RANGE_FACTOR − 1 (a pattern more than 5× its size is no image).
* **mount** (per cycle, metres, chase axes): where the camera really is with respect to the chase's centre of
  mass (mount flexure, the centre of mass moving with the fuel) differs from h_c: the image is taken from the
  displaced camera, the interpretation assumes h_c, so the position is off by the displacement whatever the
  range. This is the range-independent floor of the report's R (the constants 0.005 and 0.016 m² of eq [30]
  and [31]) and of Table IV-1's y/z column at 10 and 25 m (≈ 0.1 m at both); its size is fixed, not fitted
  per range: MOUNT_SIGMA_M.

The sizes of the first three are not in the report. They are calibrated so that the whole vision stage
reproduces Table IV-1 at its five ranges (``./avrd fit-sensor-models``, which writes ``data/paper_sensor.json``
and its figure) and interpolated linearly in log range between them (held constant beyond the ends). The tracker and
scale modes act in the camera in use (its pixels, its pattern), so the 128-line camera (3.8× larger pixels) is
correspondingly worse; the sync mode keeps its angle on both cameras (:func:`sync_scale_for`).

What the calibration says (docs/results/sensor-models/fit.md): within 10 % of every Table IV-1 entry with a
tracker noise of 0–1.5 px and a scale instability of 1–4 % out to 50 m, plausible for a 1984 tube and tracker.
Beyond 50 m the table needs a line-of-sight error of 21–101 px (0.4°–1.7°) and a 10–43 % range error: far
more than sync jitter could give. The report does not say where its long-range errors came from (the
interpretation's own ill-conditioning on a pattern a few pixels wide is the likely cause, which ATITUD's
weak-perspective start would amplify); the model reproduces their size, not their cause, and the ``modern``
sensor is there for the physically rendered behaviour alone.
"""
from __future__ import annotations

import json
import pathlib
from dataclasses import asdict, dataclass
from functools import lru_cache

import numpy as np

CALIBRATION_FILE = pathlib.Path(__file__).resolve().parents[1] / "data" / "paper_sensor.json"
MIN_RANGE_FACTOR = 0.2
"""The scale mode never makes the implied range less than this fraction of the true one (see ``scale``)."""
MOUNT_SIGMA_M = (0.07, 0.093, 0.093)
"""1σ of the camera's displacement per chase axis (x = boresight), m: √0.005 along the boresight (eq [30]'s
constant) and, across it, just below Table IV-1's 10–25 m y/z floor (0.096–0.100 m): a line-of-sight error
large enough to make that floor would turn the measured attitude by as much (0.57° at 10 m with DOCK's 25 mm lens,
against the table's 0.362°), so the floor is the camera's displacement, which moves the position only (eq [31]'s
constant, √0.016 = 0.126 m, is above the table's own floor)."""


@dataclass(frozen=True)
class VideoErrorModes:
    """1σ of each mode at each calibration range."""

    ranges_m: tuple[float, ...] = (10.0, 25.0, 50.0, 100.0, 286.0)
    tracker_px: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)
    sync_px: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)
    scale: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)

    def at(self, range_m: float) -> tuple[float, float, float]:
        """(tracker px, sync px, scale) at ``range_m``: linear in log range between the calibration ranges (a size
        the fit put at zero stays a clean zero-to-value ramp), constant beyond the ends."""
        lr = np.log(min(max(float(range_m), self.ranges_m[0]), self.ranges_m[-1]))  # np.clip's value, NaN kept
        x = _log_ranges(tuple(self.ranges_m))

        def interp(values: tuple[float, ...]) -> float:
            return float(np.interp(lr, x, _as_array(tuple(values))))

        return interp(self.tracker_px), interp(self.sync_px), interp(self.scale)

    def to_json(self) -> dict:
        return {k: list(v) for k, v in asdict(self).items()}


@lru_cache(maxsize=32)
def _log_ranges(ranges_m: tuple[float, ...]) -> np.ndarray:
    """log of the calibration ranges (computed once per calibration: ``at`` runs every cycle)."""
    out = np.log(np.asarray(ranges_m))
    out.flags.writeable = False
    return out


@lru_cache(maxsize=128)
def _as_array(values: tuple[float, ...]) -> np.ndarray:
    out = np.asarray(values, dtype=float)
    out.flags.writeable = False
    return out


def save_modes(modes: VideoErrorModes, path: pathlib.Path = CALIBRATION_FILE, provenance: dict | None = None) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({**modes.to_json(), "provenance": provenance or {}}, indent=2) + "\n")
    calibrated_modes.cache_clear()


@lru_cache(maxsize=1)
def calibrated_modes() -> VideoErrorModes:
    """The committed calibration (ValueError when it is missing: run ./avrd fit-sensor-models)."""
    if not CALIBRATION_FILE.is_file():
        raise ValueError(f"no paper sensor calibration at {CALIBRATION_FILE} (run ./avrd fit-sensor-models)")
    data = json.loads(CALIBRATION_FILE.read_text())
    return VideoErrorModes(**{k: tuple(float(x) for x in data[k]) for k in ("ranges_m", "tracker_px", "sync_px",
                                                                           "scale")})


def mount_displacement(rng: np.random.Generator) -> np.ndarray:
    """One cycle's camera displacement (chase axes, m); draws 3 normals."""
    return np.asarray(MOUNT_SIGMA_M) * rng.standard_normal(3)


def cycle_offsets(modes: VideoErrorModes, range_m: float, lamp_px: np.ndarray, centre_px: np.ndarray,
                  rng: np.random.Generator, sync_scale: float = 1.0) -> np.ndarray:
    """Pixel offsets (n, 2) to add to the n flashes' true lamp images ``lamp_px`` (n, 2: col, row), given the
    image of the aid's centre at each flash ``centre_px`` (n, 2), for one cycle at ``range_m``.

    Always draws 2 + 1 + 2n normals (sync, scale, tracker), so the stream stays aligned whatever is visible.
    ``sync_scale`` turns the calibrated sync (pixels of the broadcast camera) into pixels of the camera in use:
    the line-of-sight mode is kept as an angle (:func:`sync_scale_for`).
    """
    tracker, sync, scale = modes.at(range_m)
    common = sync * sync_scale * rng.standard_normal(2)
    eps = max(scale * rng.standard_normal(), MIN_RANGE_FACTOR - 1.0)
    size_factor = 1.0 / (1.0 + eps)  # the pattern's size × 1/(1 + ε): the range it implies × (1 + ε)
    noise = tracker * rng.standard_normal((len(lamp_px), 2))
    return common + (size_factor - 1.0) * (np.asarray(lamp_px, dtype=float) - np.asarray(centre_px, dtype=float)) \
        + noise


def sync_scale_for(pixel_m: float, broadcast_pixel_m: float) -> float:
    """Pixels of a camera per pixel of the broadcast one, for the sync mode. The calibration is on the broadcast
    camera; tracker noise is a pixel-level effect and stays in the camera's own pixels (so the 128-line camera is
    worse), but the line-of-sight mode beyond 50 m stands for errors the report does not explain (0.4°–1.7°), so it
    is not scaled up with the pixel: the same angle on both cameras."""
    return float(broadcast_pixel_m) / float(pixel_m)


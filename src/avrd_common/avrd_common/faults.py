"""The ``faults`` section of the scenario: hardware failures injected into the sensor and truth models (issue 12 §1).

Each key breaks one piece of hardware from ``start_s`` on (sim time, s). Faults live where the hardware is
simulated, never in the flight software, which learns of a failure only through its effects:

* the docking aid and the camera (``avrd_vision.core.sensor.CameraSensor``): ``dead_lamps`` never light,
  ``dim_lamps_factor`` scales the lamps' brightness (the lamp signal the renderer draws, so a dim lamp is lost
  against the threshold far out and seen again closer in), ``frame_drop_probability`` loses single frames (the
  flight software receives a black frame), ``camera_blackout_s`` loses every frame of a time window; with several
  docking aids (``target.aid_set``, avrd_common.aids) the lamp faults are on the docking-face aid (aid 0) only,
  the camera faults on every frame;
* the thrusters (``avrd_sim.core.truth.TruthModel``): ``stuck_off_thrusters`` never fire, ``stuck_on_thrusters``
  fire whatever is commanded for ``stuck_on_duration_s``, ``thrust_bias`` scales every firing's force (and its
  fuel flow: the valve opens wider or less);
* the IMU (``avrd_sim.core.imu``): ``imu_rate_bias_deg_s`` is added to the measured body rate (the attitude
  channel, the report's platform gimbal angles, is not affected).

The frame drops are drawn from the camera's own fault stream, and a section at its defaults changes nothing:
a run with every fault at its default is bit-identical to a run of a scenario without the section (tested).

Pure data and small helpers, no ROS and no stage package (the sim and vision stages import this).
"""
from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import Any, Union

from .constants import FLASH_SEQUENCE, N_THRUSTERS
from .schema import ConfigError

N_LAMPS = len(set(FLASH_SEQUENCE))
_EPS_T = 1e-9  # s: a time within this of start_s counts as after it

FloatOrLamps = Union[float, tuple[float, ...]]
FloatOrThrusters = Union[float, tuple[float, ...]]


@dataclass(frozen=True)
class FaultsConfig:
    """Injected hardware faults (none by default); each acts from ``start_s`` on."""

    start_s: float = field(
        default=0.0, metadata={"min": 0.0, "doc": "sim time from which every fault below acts, s"})
    dead_lamps: tuple[int, ...] = field(
        default=(), metadata={"min": 1, "max": N_LAMPS,
                              "doc": "lamps of the docking(-face) aid (1-3) that never light, e.g. [2]"})
    dim_lamps_factor: FloatOrLamps = field(
        default=1.0, metadata={"min": 0.0, "max": 1.0,
                               "doc": "brightness of the (docking-face aid's) lamps relative to nominal: one "
                                      "factor for all, or [l1, l2, l3] (1: nominal; the auto-iris still acts on what "
                                      "it sees)"})
    frame_drop_probability: float = field(
        default=0.0, metadata={"min": 0.0, "max": 1.0,
                               "doc": "probability that a flash's frame is lost (the flight software gets a black "
                                      "frame); drawn from its own random stream"})
    camera_blackout_s: Union[tuple[float, float], None] = field(
        default=None, metadata={"min": 0.0,
                                "doc": "[t0, t1]: every frame taken in this sim-time window is lost, s (and after "
                                       "start_s)"})
    stuck_off_thrusters: tuple[int, ...] = field(
        default=(), metadata={"min": 1, "max": N_THRUSTERS,
                              "doc": "thrusters (1-14) that never fire, e.g. [2]"})
    stuck_on_thrusters: tuple[int, ...] = field(
        default=(), metadata={"min": 1, "max": N_THRUSTERS,
                              "doc": "thrusters (1-14) that fire whatever is commanded, for stuck_on_duration_s"})
    stuck_on_duration_s: float = field(
        default=5.0, metadata={"min": 0.0, "max": 1e6,
                               "doc": "how long the stuck-on thrusters stay on from start_s (then they work "
                                      "again), s"})
    thrust_bias: FloatOrThrusters = field(
        default=0.0, metadata={"min": -1.0, "max": 1.0,
                               "doc": "relative error of every firing's force and fuel flow: one value for all "
                                      "thrusters, or a list of 14 (-0.2: 20 % weak; -1: no thrust)"})
    imu_rate_bias_deg_s: tuple[float, float, float] = field(
        default=(0.0, 0.0, 0.0), metadata={"min": -10.0, "max": 10.0,
                                           "doc": "constant bias of the IMU's measured body rate, per axis, deg/s"})

    def validate(self, path: str) -> None:
        def where(key: str) -> str:
            return f"{path}.{key}" if path else key

        for key in ("dead_lamps", "stuck_off_thrusters", "stuck_on_thrusters"):
            ids = getattr(self, key)
            if len(set(ids)) != len(ids):
                raise ConfigError(where(key), f"a number is given twice: {list(ids)}")
        both = sorted(set(self.stuck_off_thrusters) & set(self.stuck_on_thrusters))
        if both:
            raise ConfigError(where("stuck_on_thrusters"), f"thruster {both[0]} is also in stuck_off_thrusters")
        if isinstance(self.dim_lamps_factor, tuple) and len(self.dim_lamps_factor) != N_LAMPS:
            raise ConfigError(where("dim_lamps_factor"),
                              f"one factor or a list of {N_LAMPS} (one per lamp), got {len(self.dim_lamps_factor)}")
        if isinstance(self.thrust_bias, tuple) and len(self.thrust_bias) != N_THRUSTERS:
            raise ConfigError(where("thrust_bias"),
                              f"one value or a list of {N_THRUSTERS} (one per thruster), got {len(self.thrust_bias)}")
        if self.camera_blackout_s is not None and self.camera_blackout_s[1] < self.camera_blackout_s[0]:
            raise ConfigError(where("camera_blackout_s"),
                              f"[t0, t1] with t0 ≤ t1, got {list(self.camera_blackout_s)}")

    # --- what is active -------------------------------------------------------------------------------
    def started(self, t: float) -> bool:
        """Do the faults act at sim time ``t``?"""
        return t + _EPS_T >= self.start_s

    def lamp_factors(self) -> tuple[float, ...]:
        """Brightness of lamps 1..3 once the faults act (0 for a dead lamp)."""
        dim = self.dim_lamps_factor
        f = dim if isinstance(dim, tuple) else (float(dim),) * N_LAMPS
        return tuple(0.0 if k + 1 in self.dead_lamps else float(f[k]) for k in range(N_LAMPS))

    def thrust_factors(self) -> tuple[float, ...]:
        """1 + bias of thrusters 1..14."""
        b = self.thrust_bias
        return tuple(1.0 + float(v) for v in (b if isinstance(b, tuple) else (b,) * N_THRUSTERS))

    def camera_faults(self) -> bool:
        return bool(self.dead_lamps or any(f != 1.0 for f in self.lamp_factors()) or self.frame_drop_probability > 0.0
                    or self.camera_blackout_s is not None)

    def thruster_faults(self) -> bool:
        return bool(self.stuck_off_thrusters or self.stuck_on_thrusters
                    or any(f != 1.0 for f in self.thrust_factors()))

    def imu_faults(self) -> bool:
        return any(v != 0.0 for v in self.imu_rate_bias_deg_s)

    def blacked_out(self, t: float) -> bool:
        """Is a frame taken at ``t`` lost to the blackout?"""
        w = self.camera_blackout_s
        return w is not None and self.started(t) and w[0] - _EPS_T <= t <= w[1] + _EPS_T

    def stuck_on_window(self) -> tuple[float, float]:
        """[start, end) of the stuck-on thrusters' firing, s."""
        return self.start_s, self.start_s + self.stuck_on_duration_s


NO_FAULTS = FaultsConfig()


def _text(value: Any) -> str:
    return json.dumps(list(value) if isinstance(value, tuple) else value, separators=(",", ":"))


def active_faults(cfg: FaultsConfig) -> list[str]:
    """The faults the scenario injects, as ``key=value`` texts (the ``--faults`` form; ``start_s`` when it is not 0
    and a fault is set); [] for none. What a run's summary and a campaign row record."""
    out = [f"{f.name}={_text(getattr(cfg, f.name))}" for f in dataclasses.fields(cfg)
           if f.name not in ("start_s", "stuck_on_duration_s") and getattr(cfg, f.name) != getattr(NO_FAULTS, f.name)]
    if cfg.stuck_on_thrusters:
        out.append(f"stuck_on_duration_s={_text(cfg.stuck_on_duration_s)}")
    if out and cfg.start_s != 0.0:
        out.insert(0, f"start_s={_text(cfg.start_s)}")
    return out


def fault_overrides(items: list[str]) -> list[str]:
    """``--faults KEY=VALUE`` items as scenario overrides (``faults.KEY=VALUE``; a ``faults.`` prefix is allowed).
    Raises ConfigError for an item that is not KEY=VALUE; the values are checked when the scenario is built."""
    out = []
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(item, "--faults takes KEY=VALUE (e.g. frame_drop_probability=0.3)")
        key = key if key.startswith("faults.") else f"faults.{key}"
        out.append(f"{key}={value}")
    return out

"""Stage data of the two auxiliary sensors (issue 13 §2, §3): the RF range/direction aid and the accelerometers.

The report's conclusion (MCR-84-502 §III.B) names both as what would help most once the docking aid rotates out of
view: "an auxiliary RF guidance system that could provide at least range and direction to the target when the
docking aid is out of view", and "precision accelerometers … would also help by slowing the growth of estimation
error". The sensor models (truth → these) are :mod:`avrd_sim.core.aux_sensors`; the position filter
(:mod:`avrd_estimation.core.position_filter`) takes them. Each carries the covariance its sensor states (as a
:class:`~avrd_common.types.NavMeasurement` carries its R), so the flight software needs no second copy of the noise
model. :func:`through_wire` is what crossing the topic does (times to the nanosecond, the rest float64), as
:func:`avrd_common.wire.through_wire` for the other types.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np

from .wire import wire_time


@dataclass
class RangeDirection:
    """RF aid at the measurement epoch ``t``: range to the target centre and the unit line of sight to it, chase body
    axes; ``range_sigma_m`` and ``direction_sigma_rad`` (per axis across the line of sight) as the sensor states
    them. ``valid`` false (beyond the aid's range) carries no measurement."""

    cycle: int
    t: float
    valid: bool
    range_m: float = 0.0
    direction_body: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    range_sigma_m: float = 0.0
    direction_sigma_rad: float = 0.0
    reason: str = ""


@dataclass
class VelocityIncrement:
    """Accelerometers over [t_start, t]: the velocity increment Δv = ∫ a dt and its effect on position at ``t``,
    Δp = ∫ (t − s) a(s) ds, of the measured specific force (thrust only: the accelerometers do not feel gravity),
    primary frame; ``cov`` (6×6, m², m²/s, (m/s)²) the covariance of (Δp, Δv) the sensor states. ``valid`` false
    (the first cycle: no interval yet) carries no measurement."""

    cycle: int
    t: float
    valid: bool
    t_start: float = 0.0
    delta_p: np.ndarray = field(default_factory=lambda: np.zeros(3))
    delta_v: np.ndarray = field(default_factory=lambda: np.zeros(3))
    cov: np.ndarray = field(default_factory=lambda: np.zeros((6, 6)))


S = TypeVar("S", "RangeDirection", "VelocityIncrement")


def through_wire(x: S) -> S:
    """A copy of ``x`` as its message delivers it (times in whole nanoseconds, every other field float64)."""
    if isinstance(x, RangeDirection):
        return RangeDirection(  # type: ignore[return-value]
            int(x.cycle), wire_time(x.t), bool(x.valid), float(x.range_m),
            np.array(x.direction_body, dtype=float).reshape(3), float(x.range_sigma_m), float(x.direction_sigma_rad),
            str(x.reason))
    if isinstance(x, VelocityIncrement):
        return VelocityIncrement(  # type: ignore[return-value]
            int(x.cycle), wire_time(x.t), bool(x.valid), wire_time(x.t_start),
            np.array(x.delta_p, dtype=float).reshape(3), np.array(x.delta_v, dtype=float).reshape(3),
            np.array(x.cov, dtype=float).reshape(6, 6))
    raise TypeError(f"through_wire: no message for {type(x).__name__}")

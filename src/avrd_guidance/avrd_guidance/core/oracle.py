"""Truth-fed reference guidance ("--guidance oracle"): the paper's strategy with perfect knowledge.

Not in the report: a yardstick for the estimators and the paper guidance. It runs the same THRUST chain
(:func:`avrd_guidance.core.thrust.plan`: RPY errors, SETGOL goal on the docking axis with the
misalignment allowance as the shrinking standoff, MODGOL detour at the safe radius, CONLAW with
deadbands and capped closing speed, minimum-fuel pulse allocation) on the chase and target truth at the
command time, with zero position covariance (no σ margin, no back-away) and no anticipation: instead the
goal's velocity ω × r is fed forward, so the chase matches the motion of the docking port.

The truth refers to an earlier instant than the command (the 4th-flash truth, 0.6333 s before the command
time): it is then carried to ``t_cmd`` ballistically, plus the part of the
previous command fired after the truth's instant, with both attitudes moved on at their body rates.
"""
from __future__ import annotations

import numpy as np

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common.constants import N_THRUSTERS
from avrd_common.geometry import Geometry, ThrusterLayout
from avrd_common.types import GuidanceInput, GuidanceOutput, GuidanceStatus, ThrusterCommand

from ..config import GuidanceConfig
from .thrust import Knowledge, lens_for_range, plan, unseen_dv


def _finite(*arrays: object) -> bool:
    try:
        return all(np.all(np.isfinite(np.asarray(a, dtype=float))) for a in arrays)
    except (TypeError, ValueError):
        return False


class OracleGuidance:
    """Perfect-knowledge guidance: one command per decision cycle, from the truth of its 4th flash."""

    def __init__(self, config: GuidanceConfig, geometry: Geometry) -> None:
        self.config = config
        self.layout: ThrusterLayout = config.vehicle.layout()
        self.geometry = geometry
        self.reset()

    def reset(self) -> None:
        self._last: ThrusterCommand | None = None

    def step(self, inputs: GuidanceInput) -> GuidanceOutput:
        """Command from the truth at the command time; non-finite truth ⇒ hold (all durations 0) with a reason."""
        ci = inputs.truth
        if ci is None:
            raise ValueError("oracle guidance needs the truth of the cycle")
        cycle, t_cmd = int(ci.cycle), ci.t0 + c.COMMAND_OFFSET
        chase, target = ci.flashes[-1].chase, ci.flashes[-1].target
        ok = _finite(chase.position, chase.velocity, chase.attitude, chase.rate_body, chase.mass, chase.t,
                     target.attitude, target.angular_momentum, target.rate_body, target.t, t_cmd)
        if not ok or chase.mass <= 0.0 or np.linalg.norm(chase.attitude) == 0.0 or np.linalg.norm(target.attitude) == 0:
            why = "non-finite or degenerate truth"
            self._last = ThrusterCommand(cycle, t_cmd, np.zeros(N_THRUSTERS), "long", "hold", why)
            return GuidanceOutput(self._last, GuidanceStatus(cycle, t_cmd, "hold", why, "oracle"))
        w_c = np.asarray(chase.rate_body, dtype=float)
        w_t = np.asarray(target.rate_body, dtype=float)
        q_c = qt.integrate_body_rate(qt.normalize(chase.attitude), w_c, max(t_cmd - chase.t, 0.0))
        q_t = qt.integrate_body_rate(qt.normalize(target.attitude), w_t, max(t_cmd - target.t, 0.0))
        dt = max(t_cmd - chase.t, 0.0)
        dv = unseen_dv(self._last, self.layout, chase.t, t_cmd, qt.dcm(q_c), float(chase.mass))
        know = Knowledge(
            chase_pos=np.asarray(chase.position, dtype=float) + (np.asarray(chase.velocity) + 0.5 * dv) * dt,
            chase_vel=np.asarray(chase.velocity, dtype=float) + dv,
            q_c=q_c,
            w_c_body=w_c,
            mass=float(chase.mass),
            q_t=q_t,
            l_t=np.asarray(target.angular_momentum, dtype=float),
            w_t_body=w_t,
            pos_cov=np.zeros((3, 3)),
        )
        durations, status = plan(know, self.config, self.layout, self.geometry, "phase3", anticipate=False)
        durations = np.clip(durations, 0.0, c.CYCLE_DT)
        lens = lens_for_range(status.range_m, self.config)
        self._last = ThrusterCommand(cycle, t_cmd, durations, lens, status.mode)
        status.cycle, status.t, status.profile, status.mass_kg = cycle, t_cmd, "oracle", float(chase.mass)
        return GuidanceOutput(self._last, status)

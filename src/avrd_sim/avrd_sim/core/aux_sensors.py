"""The auxiliary sensors (issue 13 §2, §3), truth → measurement: the RF range/direction aid and the accelerometers.

MCR-84-502 §III.B: once the docking aid turns out of view the chase dead-reckons and "loses confidence with every
firing"; an "auxiliary RF guidance system that could provide at least range and direction to the target when the
docking aid is out of view" and "precision accelerometers" would help. The report gives neither a model; ours
(the noise stated in :class:`avrd_sim.config.RfConfig` and :class:`avrd_sim.config.AccelerometerConfig`):

* **RF aid** (:class:`RfSensor`), once per decision cycle at the measurement epoch (the 4th flash), from the chase
  truth then: range ρ = |r| (target centre at the primary origin) plus N(0, (a + b ρ)²); the line of sight
  u = −r/ρ in chase body axes, turned by a small random rotation of σ_θ per axis across it (u' = normalise(u +
  σ_θ (n − (n·u) u)), n ~ N(0, I₃)). Four normals per cycle, whether or not the target is in range, so its
  stream never depends on the trajectory's history of validity. None beyond ``max_range_m`` (``valid`` false).
* **Accelerometers** (:class:`Accelerometer`): the truth model integrates the thrust's specific force between two
  measurement epochs exactly as it applies it (``TruthModel`` with ``accelerometer=True``: per RK4 sub-step, the
  body force rotated with the mean of the sub-step's end attitudes, over the mean mass), as Δv = ∫ a dt and
  Δp = ∫ (t_b − s) a(s) ds. The sensor adds, in the chase body axes at the epoch, a per-run constant bias b and
  scale-factor error s per axis (drawn at reset) and white noise of velocity random walk σ_w, whose (Δp, Δv) over
  T have covariance σ_w² [[T³/3, T²/2], [T²/2, T]] per axis (six normals per interval). The covariance it states
  is that white term, the bias's σ_b² [[T⁴/4, T³/2], [T³/2, T²]] (a per-run constant stated as if it were new
  each interval: the filter uses the increments only over intervals that fire, see
  :mod:`avrd_estimation.core.position_filter`) and the scale factor's σ_s² on the measured body increments.

Each sensor has its own generator from its own seed (``derive_seed(seed, "rf")``, ``derive_seed(seed,
"accelerometer")``), so switching one on or off changes no other stream: the truth, IMU, thrust errors and
camera draws stay the same.
"""
from __future__ import annotations

import math

import numpy as np

from avrd_common import quaternion as qt
from avrd_common.sensor_types import RangeDirection, VelocityIncrement
from avrd_common.types import ChaseTruth
from avrd_sim.config import AccelerometerConfig, RfConfig


class RfSensor:
    """The RF range/direction aid (module docstring); ``reset`` then one ``measure`` per cycle."""

    def __init__(self, config: RfConfig, seed: int) -> None:
        self.config = config
        self._seed = int(seed)
        self.reset()

    def reset(self) -> None:
        self._rng = np.random.default_rng(self._seed)

    def measure(self, cycle: int, chase: ChaseTruth) -> RangeDirection:
        cfg = self.config
        noise = self._rng.standard_normal(4)
        r = np.asarray(chase.position, dtype=float)
        rho = float(np.linalg.norm(r))
        if rho > cfg.max_range_m or rho == 0.0:
            return RangeDirection(cycle, chase.t, False, reason=f"out of range ({rho:.1f} m > {cfg.max_range_m:g} m)")
        s_r = cfg.range_sigma_m + cfg.range_sigma_rel * rho
        s_d = math.radians(cfg.direction_sigma_deg)
        u = qt.dcm(chase.attitude) @ (-r / rho)
        n = noise[1:]
        u_meas = u + s_d * (n - float(n @ u) * u)
        return RangeDirection(cycle, chase.t, True, rho + s_r * float(noise[0]), u_meas / np.linalg.norm(u_meas),
                              s_r, s_d)


class Accelerometer:
    """The accelerometer triad (module docstring); ``reset`` then one ``measure`` per epoch with the truth's
    thrust increments since the previous epoch (None at the first)."""

    def __init__(self, config: AccelerometerConfig, seed: int) -> None:
        self.config = config
        self._seed = int(seed)
        self.reset()

    def reset(self) -> None:
        cfg = self.config
        self._rng = np.random.default_rng(self._seed)
        self.bias = cfg.bias_sigma_mps2 * self._rng.standard_normal(3)
        self.scale = cfg.scale_factor_sigma * self._rng.standard_normal(3)

    def stated_cov(self, t_interval: float, dp_body: np.ndarray, dv_body: np.ndarray, rot: np.ndarray) -> np.ndarray:
        """The 6×6 covariance of (Δp, Δv), primary frame, it states for an interval of ``t_interval`` s whose
        measured body increments are ``dp_body``, ``dv_body``; ``rot`` = A (primary → body) at the epoch."""
        cfg, t = self.config, float(t_interval)
        white = cfg.velocity_random_walk**2 * np.array([[t**3 / 3, t**2 / 2], [t**2 / 2, t]])
        bias = cfg.bias_sigma_mps2**2 * np.array([[t**4 / 4, t**3 / 2], [t**3 / 2, t**2]])
        c = np.kron(white + bias, np.eye(3))
        s2 = cfg.scale_factor_sigma**2
        c[:3, :3] += s2 * np.diag(dp_body * dp_body)
        c[:3, 3:] += s2 * np.diag(dp_body * dv_body)
        c[3:, :3] += s2 * np.diag(dp_body * dv_body)
        c[3:, 3:] += s2 * np.diag(dv_body * dv_body)
        b = np.kron(np.eye(2), rot.T)
        out = b @ c @ b.T
        return 0.5 * (out + out.T)

    def measure(self, cycle: int, chase: ChaseTruth,
                increment: tuple[float, np.ndarray, np.ndarray] | None) -> VelocityIncrement:
        """``increment`` = (interval start, true Δp, true Δv) of the thrust, primary frame, up to ``chase.t``."""
        cfg = self.config
        noise = self._rng.standard_normal(6)
        if increment is None:
            return VelocityIncrement(cycle, chase.t, False, chase.t)
        t_start, dp, dv = increment
        t = chase.t - t_start
        rot = qt.dcm(chase.attitude)
        dp_b, dv_b = rot @ dp, rot @ dv
        # white noise: (w_p, w_v) per axis from the Cholesky factor of σ_w² [[T³/3, T²/2], [T²/2, T]]
        l11 = math.sqrt(t**3 / 3)
        l21 = (t**2 / 2) / l11 if l11 > 0 else 0.0
        l22 = math.sqrt(max(t - l21 * l21, 0.0))
        w_p = cfg.velocity_random_walk * l11 * noise[:3]
        w_v = cfg.velocity_random_walk * (l21 * noise[:3] + l22 * noise[3:])
        e_p = self.scale * dp_b + self.bias * (t * t / 2) + w_p
        e_v = self.scale * dv_b + self.bias * t + w_v
        m_p, m_v = dp_b + e_p, dv_b + e_v
        return VelocityIncrement(cycle, chase.t, True, t_start, rot.T @ m_p, rot.T @ m_v,
                                 self.stated_cov(t, m_p, m_v, rot))

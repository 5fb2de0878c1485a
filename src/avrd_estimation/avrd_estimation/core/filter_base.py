"""What both filters share: the lifecycle, the epoch and stamp checks, the refusal notes, the estimate.

A filter's epoch is the measurement epoch (the 4th flash) it last propagated to. Each cycle k brings
measurement k (stamped at that epoch) and the command of cycle k−1, which fired between the epochs, so
``step`` is: the first measurement starts the filter at its epoch; later ones are preceded by the
propagation with the command (PROPES / PRPESA) to the new epoch; then the update (INCORP / INCRPA). This
order is written here once; the ROS nodes and the pure pipeline only call ``step``.

Refused inputs (a stamp that is not the epoch, a duplicate, NaNs, a bad covariance, a bad next epoch) never
touch the state: they are counted in ``rejected_total`` and said in the next estimate's ``reason``.

**Lock-out recovery** (:class:`ConsistentRejections`): a χ² gate protects a filter from outliers, but once
the estimate itself has drifted (a long dead-reckoning stretch, the lens switch reacquiring the aid) it
rejects every good measurement and never recovers. So the gated measurements since the last accepted one are
kept; when ``N`` of them agree with each other — their innovations fit an offset plus a drift,
e_i = a + b (t_i − t_N), to within their noise (weighted least squares, residual χ² with 3N − 6 dof at
``recovery_probability``) — the filter is wrong, not they: it is re-initialised from them (the subclass says
how) and the estimate of that cycle says ``recovered``. Outliers do not agree with each other and never
trigger it.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Generic, TypeVar

import numpy as np

from avrd_common.types import AttitudeEstimate, FilterInput, NavMeasurement, PositionEstimate, ThrusterCommand

from .validation import check_stamp

E = TypeVar("E", PositionEstimate, AttitudeEstimate)


class ConsistentRejections:
    """The gated innovations since the last accepted update, and whether they agree (module docstring)."""

    def __init__(self, needed: int, probability: float) -> None:
        self.needed = int(needed)
        self.probability = float(probability)
        self.clear()

    def clear(self) -> None:
        self.t: list[float] = []
        self.e: list[np.ndarray] = []
        self.r: list[np.ndarray] = []

    def add(self, t: float, innovation: np.ndarray, noise_cov: np.ndarray) -> None:
        self.t.append(float(t))
        self.e.append(np.asarray(innovation, dtype=float))
        self.r.append(np.asarray(noise_cov, dtype=float))
        if len(self.t) > self.needed:  # only the latest N count
            self.t, self.e, self.r = self.t[1:], self.e[1:], self.r[1:]

    def fit(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, int] | None:
        """(offset at the latest time, its covariance, drift per second, its covariance, χ², dof) or None."""
        n = len(self.t)
        if self.needed < 2 or n < self.needed:
            return None
        t_n = self.t[-1]
        info = np.zeros((6, 6))
        rhs = np.zeros(6)
        for t, e, r in zip(self.t, self.e, self.r, strict=True):
            h = np.hstack([np.eye(3), (t - t_n) * np.eye(3)])
            w = np.linalg.inv(r)
            info += h.T @ w @ h
            rhs += h.T @ w @ e
        try:
            cov = np.linalg.inv(info)
        except np.linalg.LinAlgError:
            return None
        sol = cov @ rhs
        chi2 = 0.0
        for t, e, r in zip(self.t, self.e, self.r, strict=True):
            d = e - sol[:3] - (t - t_n) * sol[3:]
            chi2 += float(d @ np.linalg.solve(r, d))
        return sol[:3], cov[:3, :3], sol[3:], cov[3:, 3:], chi2, 3 * n - 6

    def consistent(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """The fit when the N rejections agree with each other, else None."""
        from avrd_common.stats import chi2_ppf

        f = self.fit()
        if f is None:
            return None
        a, pa, b, pb, chi2, dof = f
        if dof > 0 and chi2 > chi2_ppf(self.probability, dof):
            return None
        return a, pa, b, pb


class FilterStage(ABC, Generic[E]):
    """Lifecycle and bookkeeping of a filter stage; subclasses hold the state and the two equations."""

    estimate_type: type[E]

    def __init__(self, epoch_tolerance_s: float, t0: float | None = None, recovery_after: int = 0,
                 recovery_probability: float = 0.99) -> None:
        """``recovery_after``: N consistent gated rejections re-initialise the filter (0: never)."""
        self._tol = float(epoch_tolerance_s)
        self._t0 = t0
        self._rejections = ConsistentRejections(recovery_after, recovery_probability)
        self.reset()

    # --- lifecycle ---------------------------------------------------------------------------------
    def reset(self) -> None:
        """No epoch yet (or the constructor's t0): the first measurement starts the filter."""
        self._epoch: float | None = None
        self._updated = False
        self._rejected = 0
        self._recoveries = 0
        self._recovered_now = False
        self._rejections.clear()
        self._note = ""
        self._reset_state()
        if self._t0 is not None:
            self.start(self._t0)

    def start(self, t0: float) -> None:
        """Put the initial state (ESTATE/P, ESTA/PA) at epoch ``t0``."""
        if isinstance(t0, bool) or not isinstance(t0, (int, float)) or not math.isfinite(t0):
            raise ValueError(f"t0 must be a finite time, got {t0!r}")
        self._epoch = float(t0)

    def step(self, inputs: FilterInput) -> E:
        """Cycle k: propagate with command k−1 to measurement k's epoch (unless this is the first), update."""
        meas = inputs.measurement
        if self._epoch is None:
            self.start(meas.t)
        elif inputs.command is not None:
            self.propagate(inputs.command, meas.t)
        return self.update(meas)

    # --- the two equations (subclasses) ----------------------------------------------------------------
    @abstractmethod
    def _reset_state(self) -> None: ...

    @abstractmethod
    def update(self, meas: NavMeasurement) -> E:
        """The measurement update at ``meas.t`` (== the epoch), or dead reckoning if it is invalid."""

    @abstractmethod
    def propagate(self, command: ThrusterCommand, next_epoch: float) -> None:
        """Propagation from the epoch to ``next_epoch`` with the command's firings."""

    @abstractmethod
    def _state_and_cov(self) -> tuple[np.ndarray, np.ndarray]: ...

    # --- read-only views ---------------------------------------------------------------------------------
    @property
    def epoch(self) -> float:
        if self._epoch is None:
            raise RuntimeError("the filter has no epoch yet (no measurement, no t0)")
        return self._epoch

    @property
    def rejected_total(self) -> int:
        return self._rejected

    # --- shared bookkeeping ------------------------------------------------------------------------------
    def _admit(self, meas: NavMeasurement) -> E | None:
        """The stamp check every update starts with: a refusal estimate, or None (admitted, once per epoch)."""
        reason = check_stamp(getattr(meas, "t", None), self.epoch, self._tol, self._updated)
        if reason:
            self._rejected += 1
            return self._estimate(self._cycle_of(meas), False, float("nan"), f"rejected: {reason}", valid=False)
        self._updated = True
        return None

    @staticmethod
    def _cycle_of(meas: NavMeasurement) -> int:
        return int(getattr(meas, "cycle", -1))

    def _dead_reckoning(self, meas: NavMeasurement) -> E:
        why = getattr(meas, "reason", "") or "invalid measurement"
        return self._estimate(self._cycle_of(meas), False, float("nan"), f"dead reckoning: {why}")

    def _refuse(self, meas: NavMeasurement, reason: str, nis: float = float("nan")) -> E:
        self._rejected += 1
        return self._estimate(self._cycle_of(meas), False, nis, f"rejected: {reason}")

    def _next_epoch(self, next_epoch: object) -> float | None:
        """``next_epoch`` as a float if it is after the epoch; else the refusal is counted and noted, None."""
        try:
            te = float(next_epoch)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            te = float("nan")
        if not math.isfinite(te) or te <= self.epoch + self._tol:
            self._rejected += 1
            self._add_note(f"propagation refused: next_epoch {next_epoch!r} not after epoch {self.epoch:.6f} s")
            return None
        return te

    def _moved_to(self, te: float) -> None:
        self._epoch = te
        self._updated = False

    def _add_note(self, note: str) -> None:
        self._note = f"{self._note}; {note}" if self._note else note

    def _estimate(self, cycle: int, used: bool, nis: float, reason: str, valid: bool = True) -> E:
        if self._note:
            reason = f"{reason}; {self._note}" if reason else self._note
            self._note = ""
        state, cov = self._state_and_cov()
        recovered, self._recovered_now = self._recovered_now, False
        return self.estimate_type(cycle=cycle, t=self.epoch, state=state, cov=cov, measurement_used=used,
                                  rejected_total=self._rejected, nis=nis, valid=valid and self._converged(),
                                  reason=reason, recovered=recovered, recoveries_total=self._recoveries)

    def _converged(self) -> bool:
        """Whether the estimate may be planned on (the attitude filter states a criterion; always, by default)."""
        return True

    # --- lock-out recovery ----------------------------------------------------------------------------------
    def _gated(self, innovation: np.ndarray, noise_cov: np.ndarray) -> bool:
        """Record a gated measurement's innovation; True when the filter was re-initialised from the rejections."""
        self._rejections.add(self.epoch, innovation, noise_cov)
        fit = self._rejections.consistent()
        if fit is None:
            return False
        self._recover(*fit)
        self._rejections.clear()
        self._recoveries += 1
        self._recovered_now = True
        return True

    def _accepted(self) -> None:
        self._rejections.clear()

    def _recover(self, offset: np.ndarray, offset_cov: np.ndarray, drift: np.ndarray, drift_cov: np.ndarray) -> None:
        """Re-initialise from the agreeing rejections (subclasses)."""
        raise NotImplementedError

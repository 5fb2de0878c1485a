"""What a run returns: :class:`RunResult` (both engines, the ``--json`` object) and :class:`CycleRecord`.

One dataclass instead of a 25-key dict: every engine (the pure pipeline, the graph in one process or many)
fills the same fields, and :meth:`RunResult.to_json` is the ``./avrd run --json`` object (keys and units as
documented in README "Other commands"). Fields an engine does not measure stay None.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from avrd_common.outcomes import Outcome
from avrd_common.types import (
    AttitudeEstimate,
    FlashTruth,
    GuidanceStatus,
    NavMeasurement,
    PositionEstimate,
    ThrusterCommand,
)


@dataclass
class CycleRecord:
    """One decision cycle of a recorded pure run: what each stage produced (``run_pure(record=True)``)."""

    cycle: int
    truth: FlashTruth  # truth at the measurement epoch (4th flash)
    measurement: NavMeasurement
    position: PositionEstimate
    attitude: AttitudeEstimate | None
    command: ThrusterCommand
    status: GuidanceStatus


@dataclass
class RunResult:
    """The summary of one run (any engine)."""

    state: str  # "finished" (an outcome was reached) | "aborted" (the run could not be carried out)
    outcome: Outcome
    sim_time_s: float | None = None
    fuel_used_kg: float | None = None
    misalignment_deg: float | None = None
    closing_speed_mps: float | None = None
    lateral_miss_m: float | None = None
    final_range_m: float | None = None  # m, between the docking fixture tips at the end
    cycles: int | None = None
    # --- the filters in closed loop (avrd_bringup.analysis.consistency) ---------------------------------------
    max_position_error_m: float | None = None
    max_attitude_error_deg: float | None = None  # over the cycles whose attitude estimate is valid
    mean_nis_position: float | None = None  # of the measurements used (3 dof: 3 expected)
    mean_nis_attitude: float | None = None
    inside_3sigma_fraction: float | None = None  # cycles with the true position inside the estimate's 3σ ellipsoid
    detail: str = ""  # why the run was aborted, or what else the engine wants to say
    # --- what was run, and how fast ---------------------------------------------------------------------
    engine: str = ""  # "pure" | "single" | "multi"
    scenario: str = ""
    seed: int | None = None
    profile: str = ""
    guidance: str = ""
    faults: list[str] | None = None  # the injected faults, as --faults KEY=VALUE texts ([]: none; None: not said)
    wall_time_s: float | None = None
    realtime_factor: float | None = None
    loop_wall_s: float | None = None  # graph: wall time from cycle 0 to the final status (no start-up)
    wall_per_cycle_s: float | None = None
    busy_per_cycle_ms_by_stage: dict[str, float] = field(default_factory=dict)
    # graph, one process: of that busy time, building and serialising the published messages (``build_serialise``,
    # avrd_ros.msg_convert.wire), rclpy's publish (``publish``: rmw and Fast DDS delivering to the other nodes) and
    # the recorder writing them (``record``), ms per cycle
    messaging_per_cycle_ms: dict[str, float] = field(default_factory=dict)
    # --- graph runs only -----------------------------------------------------------------------------------
    bag: str | None = None
    domain: int | None = None
    recorded_messages: int | None = None
    node_logs: str | None = None
    final_chase_position: list[float] | None = None
    history: list[CycleRecord] | None = None  # pure runs with record=True

    def set_consistency(self, metrics: dict[str, float | None]) -> None:
        """The five closed-loop figures (``consistency.run_metrics``)."""
        for key, value in metrics.items():
            setattr(self, key, value)

    @property
    def docked(self) -> bool:
        return self.outcome is Outcome.DOCKED

    @property
    def aborted(self) -> bool:
        return self.outcome is Outcome.ABORTED

    def to_json(self) -> dict[str, Any]:
        """The ``--json`` object: plain JSON types, NaN → None, no history."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            if f.name == "history":
                continue
            v = getattr(self, f.name)
            if isinstance(v, Outcome):
                v = v.value
            elif isinstance(v, float) and not math.isfinite(v):
                v = None
            out[f.name] = v
        out["mode"] = self.engine  # the older key name, kept for scripts that read it
        return out

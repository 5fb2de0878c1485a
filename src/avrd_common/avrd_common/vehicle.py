"""What flight software assumes about its own chase vehicle: initial mass and thruster forces.

The truth of the vehicle is the scenario's ``chase`` section (avrd_sim). The filters and guidance carry their
own model of it (``estimation.vehicle``, ``guidance.vehicle``), so a mismatch between what is flown and what
is assumed can be set on purpose; left unset (None), each key takes the chase's value when the scenario is
assembled (avrd_bringup.scenario), so by default they agree — one source, made explicit.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from .geometry import ThrusterLayout, thruster_layout


@dataclass(frozen=True)
class VehicleModel:
    initial_mass_kg: float | None = field(
        default=None, metadata={"min": 1.0, "doc": "assumed chase mass at start, kg (unset: the chase's, empty + fuel)"}
    )
    side_thrust_n: float | None = field(
        default=None, metadata={"min": 0.0, "doc": "assumed side thruster force, N (unset: the chase's)"}
    )
    axial_thrust_n: float | None = field(
        default=None, metadata={"min": 0.0, "doc": "assumed fore/aft thruster force, N (unset: the chase's)"}
    )

    def resolved(self) -> bool:
        return None not in (self.initial_mass_kg, self.side_thrust_n, self.axial_thrust_n)

    def mass(self) -> float:
        if self.initial_mass_kg is None:
            raise ValueError("vehicle model not resolved: initial_mass_kg is unset (assemble the scenario first)")
        return float(self.initial_mass_kg)

    def layout(self) -> ThrusterLayout:
        """The assumed 14-thruster layout."""
        if self.side_thrust_n is None or self.axial_thrust_n is None:
            raise ValueError("vehicle model not resolved: thrust is unset (assemble the scenario first)")
        return thruster_layout(self.side_thrust_n, self.axial_thrust_n)

"""The one shape every stage has (Basilisk-like): ``reset()``, then one ``step(inputs)`` per cycle → outputs.

The ROS nodes and the no-ROS pipeline call exactly these two methods, so what a stage does with its inputs
(lazy start at the first measurement, command-then-measurement order, image cadence, ...) is written once,
inside the stage. Inputs and outputs are the dataclasses of :mod:`avrd_common.types`.

=====================  ==========================  ==========================================
stage                  step(input)                  → output
=====================  ==========================  ==========================================
truth (avrd_sim)       SimInput(command, meas)      SimOutput(cycle truth, end of run)
vision (avrd_vision)   VisionInput(cycle, prior)    VisionOutput(measurement, image)
position filter        FilterInput(meas, command)   PositionEstimate
attitude filter        FilterInput(meas, command)   AttitudeEstimate
guidance               GuidanceInput(...)           GuidanceOutput(command, status)
=====================  ==========================  ==========================================
"""
from __future__ import annotations

from typing import Protocol, TypeVar

In = TypeVar("In", contravariant=True)
Out = TypeVar("Out", covariant=True)


class Stage(Protocol[In, Out]):
    def reset(self) -> None:
        """Back to the state before the first cycle (same configuration and seed: the same run again)."""

    def step(self, inputs: In) -> Out:
        """One cycle: consume this cycle's inputs, return this cycle's outputs."""
        ...

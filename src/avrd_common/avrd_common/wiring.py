"""Which stages run and what each one waits for: the graph's wiring, decided once from the scenario.

Scenario settings shape the graph: ``guidance_mode`` (``oracle`` guidance reads the truth instead of the
estimates), ``estimation.attitude.enabled`` (the Phase 2 system had no target-attitude filter) and the auxiliary
sensors ``sensors.rf.enabled`` and ``sensors.accelerometer.enabled`` (issue 13: the sim publishes each on its own
topic, the position filter gates on it). The
runner (which nodes to start, which endpoints to wait for), every node (which inputs gate its cycle) and
the pure pipeline read this one object instead of testing the profile each on its own.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from . import topics as tp


@dataclass(frozen=True)
class Wiring:
    oracle: bool = False
    attitude_filter: bool = True
    rf: bool = False
    accelerometer: bool = False

    @classmethod
    def of(cls, scenario: Mapping[str, Any]) -> Wiring:
        """From a validated scenario mapping (``Scenario.as_dict()``; one without ``sensors``, an older bag's, has
        both sensors off)."""
        sensors = scenario.get("sensors") or {}
        return cls(oracle=scenario["guidance_mode"] == "oracle",
                   attitude_filter=bool(scenario["estimation"]["attitude"]["enabled"]),
                   rf=bool((sensors.get("rf") or {}).get("enabled", False)),
                   accelerometer=bool((sensors.get("accelerometer") or {}).get("enabled", False)))

    def position_filter_inputs(self) -> set[str]:
        """Measurement k, command k−1, and the auxiliary sensors' cycle-k samples when they run."""
        return {"meas", "cmd"} | ({"rf"} if self.rf else set()) | ({"accel"} if self.accelerometer else set())

    def nodes(self) -> list[str]:
        """The nodes of the graph, in start order (the sim first: it owns /clock)."""
        names = [tp.SIM, tp.VISION, tp.POSITION]
        if self.attitude_filter:
            names.append(tp.ATTITUDE)
        return names + [tp.GUIDANCE]

    def vision_inputs(self) -> set[str]:
        """The truth of the cycle, and the previous cycle's estimates (the pose prior): the position filter's
        always, the attitude filter's when it runs."""
        return {"truth", "pos_prior", "prior"} if self.attitude_filter else {"truth", "pos_prior"}

    def guidance_inputs(self) -> set[str]:
        if self.oracle:
            return {"truth"}
        return {"meas", "pos"} | ({"att"} if self.attitude_filter else set())

    def expected_graph(self) -> dict[str, tuple[int, int]]:
        """(publishers, subscribers) per lockstep topic that the sim waits to see matched before cycle 0."""
        att, g = int(self.attitude_filter), int(not self.oracle)
        graph = {
            tp.CYCLE_TRUTH: (1, 2 + int(self.oracle)),  # vision, recorder (+ oracle guidance)
            tp.MEASUREMENT: (1, 3 + att + g),  # position filter, sim, recorder (+ attitude filter, guidance)
            tp.POSITION_ESTIMATE: (1, 3 + g),  # sim, recorder, vision (pose prior) (+ guidance)
            tp.THRUSTER_COMMAND: (1, 3 + att),  # sim, position filter, recorder (+ attitude filter)
            tp.RUN_STATUS: (1, 1),  # recorder
        }
        if self.attitude_filter:
            graph[tp.ATTITUDE_ESTIMATE] = (1, 3 + g)  # sim, recorder, vision (pose prior) (+ guidance)
        if self.rf:
            graph[tp.RF] = (1, 2)  # position filter, recorder
        if self.accelerometer:
            graph[tp.ACCELEROMETER] = (1, 2)  # position filter, recorder
        return graph

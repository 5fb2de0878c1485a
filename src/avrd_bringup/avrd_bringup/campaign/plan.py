"""The campaign's plan: the grid of runs (:class:`RunSpec`, run ids, seeds) and the checks of its input.

Choices where nothing else decides:

* Seeds: ``derive_seed(campaign_seed, profile, axis, float(rate), index)`` — the rate is always a float, so
  ``1000`` and ``1000.0`` are the same cell. The row's ``replay`` is an ``./avrd run`` command line that
  rebuilds exactly that scenario (same overrides text, time limit included) in the graph's single mode.
* Axes: the named principal tumbles only (``yaw``, ``pitch``, ``roll``; a vector axis does not fit a
  comma-separated list). Profiles: the keys of ``avrd_common.profile.PROFILE_DEFAULTS``.
* Bad input raises :class:`CampaignInputError` (a ValueError whose message starts with the option) from the
  checks below, which the driver calls before anything runs or is written.
"""
from __future__ import annotations

import math
import shlex
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from avrd_common.profile import PROFILE_DEFAULTS
from avrd_common.seeds import derive_seed

PROFILES: tuple[str, ...] = tuple(PROFILE_DEFAULTS)
AXES: tuple[str, ...] = ("yaw", "pitch", "roll")
ENGINES: tuple[str, ...] = ("graph", "pure")


class CampaignInputError(ValueError):
    """Bad campaign input, found before anything runs or is written; the message starts with the option."""


def num_text(x: float) -> str:
    """Shortest positional text of a number that YAML reads back as the same value (``1000``, ``2.5``)."""
    return np.format_float_positional(float(x), trim="-")


def run_id(profile: str, axis: str, rate_deg_h: float, index: int) -> str:
    """``phase3-pitch-1000-003``: unique per cell and index, a valid file name."""
    return f"{profile}-{axis}-{num_text(rate_deg_h)}-{index:03d}"


@dataclass(frozen=True)
class RunSpec:
    """Everything a worker needs for one run (plain data: it is pickled to the worker)."""

    run_id: str
    profile: str
    axis: str
    rate_deg_h: float
    index: int
    seed: int
    scenario: str
    time_limit_s: float
    engine: str
    out_dir: str
    keep_bags: bool = False
    run_timeout_s: float = 300.0
    fail: bool = False

    def overrides(self) -> list[str]:
        return [f"target.tumble_axis={self.axis}", f"target.tumble_rate_deg_h={num_text(self.rate_deg_h)}",
                f"run.time_limit_s={num_text(self.time_limit_s)}"]

    def replay(self) -> str:
        """The ``./avrd run`` command that repeats this run (graph, single mode)."""
        parts = ["./avrd", "run"]
        if self.scenario != "nominal":
            parts += ["--scenario", self.scenario]
        parts += ["--profile", self.profile]
        for item in self.overrides():
            parts += ["--set", item]
        parts += ["--seed", str(self.seed)]
        return shlex.join(parts)


def plan(profiles: Sequence[str], rates: Sequence[float], axes: Sequence[str], runs: int, campaign_seed: int,
         *, scenario: str = "nominal", time_limit_s: float = 400.0, engine: str = "pure", out_dir: str = ".",
         keep_bags: bool = False, run_timeout_s: float = 300.0, fail_run_ids: Iterable[str] = ()) -> list[RunSpec]:
    """Every (profile, axis, rate, index) of the grid, in that nesting order (inputs already validated)."""
    fail = set(fail_run_ids)
    specs = []
    for profile in profiles:
        for axis in axes:
            for rate in rates:
                for index in range(runs):
                    rid = run_id(profile, axis, rate, index)
                    specs.append(RunSpec(
                        run_id=rid, profile=profile, axis=axis, rate_deg_h=float(rate), index=index,
                        seed=derive_seed(campaign_seed, profile, axis, float(rate), index), scenario=scenario,
                        time_limit_s=float(time_limit_s), engine=engine, out_dir=str(out_dir), keep_bags=keep_bags,
                        run_timeout_s=float(run_timeout_s), fail=rid in fail))
    return specs


# --- input checks (before anything runs or is written) ---------------------------------------------------
def parse_names(value: Sequence[str] | str, known: Sequence[str], option: str) -> list[str]:
    items = [s.strip() for s in value.split(",")] if isinstance(value, str) else list(value)
    if not items or any(not isinstance(s, str) or not s for s in items):
        raise CampaignInputError(f"{option}: give at least one of {', '.join(known)} (got {value!r})")
    unknown = [s for s in items if s not in known]
    if unknown:
        raise CampaignInputError(f"{option}: unknown {', '.join(map(repr, unknown))} (known: {', '.join(known)})")
    return list(dict.fromkeys(items))


def parse_rates(value: Sequence[float] | str) -> list[float]:
    items = [s.strip() for s in value.split(",")] if isinstance(value, str) else list(value)
    if not items:
        raise CampaignInputError("rates: the rate list is empty (give tumble rates in deg/h, e.g. 500,1000)")
    out = []
    for item in items:
        if isinstance(item, bool):
            raise CampaignInputError(f"rates: {item!r} is not a number")
        try:
            r = float(item)
        except (TypeError, ValueError):
            raise CampaignInputError(f"rates: {item!r} is not a number (tumble rates in deg/h)") from None
        if not math.isfinite(r) or r < 0.0:
            raise CampaignInputError(f"rates: {item!r} must be a finite rate >= 0 deg/h")
        out.append(r)
    return list(dict.fromkeys(out))


def _positive_int(value: Any, option: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise CampaignInputError(f"{option}: must be an integer >= 1, got {value!r}")
    return int(value)


def _positive_float(value: Any, option: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise CampaignInputError(f"{option}: must be a number, got {value!r}") from None
    if isinstance(value, bool) or not math.isfinite(x) or x <= 0.0:
        raise CampaignInputError(f"{option}: must be a finite number > 0, got {value!r}")
    return x


def _check_scenarios(specs: Sequence[RunSpec]) -> None:
    """Build each cell's scenario once, so a value the schema refuses stops the campaign before it starts."""
    from avrd_common.schema import ConfigError

    from .. import scenario as scn

    seen = set()
    for s in specs:
        key = (s.profile, s.axis, s.rate_deg_h)
        if key in seen:
            continue
        seen.add(key)
        try:
            scn.load(s.scenario, s.overrides(), seed=s.seed, profile=s.profile)
        except ConfigError as exc:
            raise CampaignInputError(f"scenario: {exc}") from None

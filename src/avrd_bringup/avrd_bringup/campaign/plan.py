"""The campaign's plan: the grid of runs (:class:`RunSpec`, run ids, seeds) and the checks of its input.

Choices where nothing else decides:

* Seeds: ``derive_seed(campaign_seed, profile, axis, float(rate), index)`` — the rate is always a float, so
  ``1000`` and ``1000.0`` are the same cell. The row's ``replay`` is an ``./avrd run`` command line that
  rebuilds exactly that scenario (same overrides text, time limit included) in the graph's single mode.
* Axes: the named principal tumbles only (``yaw``, ``pitch``, ``roll``; a vector axis does not fit a
  comma-separated list). Profiles: the keys of ``avrd_common.profile.PROFILE_DEFAULTS``.
* Initial conditions (``--phase``): ``uniform`` (the default of ``./avrd campaign``) draws the target's initial
  tumble phase about the tumble axis uniformly, from a seed that depends on the cell and index but not the profile;
  ``faceon`` starts every run with the docking face toward the chase. The report's results depend on it ("depending
  on initial conditions").
* Faults (``--faults KEY=VALUE``): extra ``faults.KEY=VALUE`` overrides of every run, after the grid's own, so
  they are in the row's ``replay`` command too; the row records them (``faults``).
* Settings (``--set KEY=VALUE``): any other scenario override of every run, after the faults (in ``replay``; the
  row records them as ``sets``).
* Ablation variants (``avrd_common.profile.VARIANTS``, e.g. ``modern-rf``) are profiles of the grid: a run of one
  is its profile with the variant's overrides, and its seed is the profile's (``derive_seed`` of the base profile),
  so variant and profile fly the same starts with the same noise: a paired comparison.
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

from avrd_common.profile import PROFILE_DEFAULTS, VARIANTS, split_variant
from avrd_common.seeds import derive_seed

PROFILES: tuple[str, ...] = (*PROFILE_DEFAULTS, *VARIANTS)
AXES: tuple[str, ...] = ("yaw", "pitch", "roll")
ENGINES: tuple[str, ...] = ("graph", "pure")
DEFAULT_ENGINE = "pure"
"""``./avrd campaign``'s engine unless ``--engine`` says otherwise: the pure cores, which give the graph's
trajectories bit for bit (golden runs, test/test_pipeline_equivalence) at about twice its speed; ``graph`` runs the
ROS graph per run (the wire, the nodes, the bag) for a campaign that must exercise them."""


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
    faults: tuple[str, ...] = ()  # ``faults.KEY=VALUE`` overrides of every run (``--faults``)
    phase_deg: float | None = None  # the target's initial tumble phase (None: face-on, the scenario's own start)
    sets: tuple[str, ...] = ()  # ``KEY=VALUE`` overrides of every run (``--set``)

    @property
    def base_profile(self) -> str:
        """The scenario profile of the run (a variant's base profile; the profile itself otherwise)."""
        return split_variant(self.profile)[0]

    def overrides(self) -> list[str]:
        out = [f"target.tumble_axis={self.axis}", f"target.tumble_rate_deg_h={num_text(self.rate_deg_h)}",
               f"run.time_limit_s={num_text(self.time_limit_s)}"]
        if self.phase_deg is not None:
            out.append(f"target.initial_ypr_deg={phase_ypr_text(self.axis, self.phase_deg)}")
        return out + list(split_variant(self.profile)[1]) + list(self.faults) + list(self.sets)

    def replay(self) -> str:
        """The ``./avrd run`` command that repeats this run (graph, single mode)."""
        parts = ["./avrd", "run"]
        if self.scenario != "nominal":
            parts += ["--scenario", self.scenario]
        parts += ["--profile", self.base_profile]
        for item in self.overrides():
            parts += ["--set", item]
        parts += ["--seed", str(self.seed)]
        return shlex.join(parts)


PHASES: tuple[str, ...] = ("uniform", "faceon")
FACEON_YPR_DEG = (180.0, 0.0, 0.0)
"""The target's face-on start (the scenario default: the docking face toward the chase at −x)."""


def phase_deg_of(campaign_seed: int, axis: str, rate_deg_h: float, index: int) -> float:
    """The initial tumble phase of run ``index`` of a cell, uniform in [0, 360) deg. It does not depend on the
    profile, so the systems of a campaign meet the same starts (a paired comparison)."""
    rng = np.random.default_rng(derive_seed(campaign_seed, "phase", axis, float(rate_deg_h), index))
    return float(np.round(rng.uniform(0.0, 360.0), 3))


def phase_ypr_text(axis: str, phase_deg: float) -> str:
    """``target.initial_ypr_deg`` for a tumble phase about ``axis``: the face-on start turned by the phase about the
    tumble axis (3-2-1 angles: q₀ ⊙ rot_axis(φ) is yaw 180 + φ, pitch φ or roll φ)."""
    ypr = list(FACEON_YPR_DEG)
    ypr[{"yaw": 0, "pitch": 1, "roll": 2}[axis]] += float(phase_deg)
    return "[" + ",".join(num_text(a) for a in ypr) + "]"


def plan(profiles: Sequence[str], rates: Sequence[float], axes: Sequence[str], runs: int, campaign_seed: int,
         *, scenario: str = "nominal", time_limit_s: float = 400.0, engine: str = "pure", out_dir: str = ".",
         keep_bags: bool = False, run_timeout_s: float = 300.0, fail_run_ids: Iterable[str] = (),
         faults: Sequence[str] = (), phase: str = "faceon", sets: Sequence[str] = ()) -> list[RunSpec]:
    """Every (profile, axis, rate, index) of the grid, in that nesting order (inputs already validated).

    ``phase``: ``uniform`` draws each run's initial tumble phase (:func:`phase_deg_of`, recorded per row),
    ``faceon`` keeps the scenario's start (the docking face toward the chase)."""
    fail = set(fail_run_ids)
    specs = []
    for profile in profiles:
        for axis in axes:
            for rate in rates:
                for index in range(runs):
                    rid = run_id(profile, axis, rate, index)
                    specs.append(RunSpec(
                        run_id=rid, profile=profile, axis=axis, rate_deg_h=float(rate), index=index,
                        seed=derive_seed(campaign_seed, split_variant(profile)[0], axis, float(rate), index),
                        scenario=scenario,
                        time_limit_s=float(time_limit_s), engine=engine, out_dir=str(out_dir), keep_bags=keep_bags,
                        run_timeout_s=float(run_timeout_s), fail=rid in fail, faults=tuple(faults),
                        phase_deg=phase_deg_of(campaign_seed, axis, rate, index) if phase == "uniform" else None,
                        sets=tuple(sets)))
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


def parse_faults(items: Sequence[str] | str) -> list[str]:
    """``--faults KEY=VALUE`` items as ``faults.KEY=VALUE`` overrides (the values are checked with the scenarios)."""
    from avrd_common.faults import fault_overrides
    from avrd_common.schema import ConfigError

    try:
        return fault_overrides([items] if isinstance(items, str) else list(items))
    except ConfigError as exc:
        raise CampaignInputError(f"faults: {exc}") from None


def parse_sets(items: Sequence[str] | str) -> list[str]:
    """``--set KEY=VALUE`` items, each with a key and an ``=`` (the values are checked with the scenarios)."""
    items = [items] if isinstance(items, str) else list(items)
    for item in items:
        key, eq, _value = str(item).partition("=")
        if not eq or not key.strip():
            raise CampaignInputError(f"set: {item!r} is not KEY=VALUE (e.g. guidance.speed_max_mps=2)")
    return [str(i) for i in items]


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
            scn.load(s.scenario, s.overrides(), seed=s.seed, profile=s.base_profile)
        except ConfigError as exc:
            raise CampaignInputError(f"scenario: {exc}") from None

"""The one scenario schema: a YAML file, ``--set key=value`` overrides and profile defaults, validated on load.

Units SI, frames and quaternion order as in avrd_common.quaternion / avrd_common.geometry (REP-103).
Each package owns its section's dataclass; this module composes them and refuses bad input before anything
starts (the CLI exits with status 2 and one message naming the field).
"""

from __future__ import annotations

import copy
import dataclasses
import pathlib
from dataclasses import dataclass, field
from typing import Any, Literal, cast

import yaml

from avrd_common import constants as c
from avrd_common.profile import PROFILE_DEFAULTS
from avrd_common.run_config import RunConfig
from avrd_common.schema import ConfigError, build, set_dotted, to_dict
from avrd_common.vehicle import VehicleModel
from avrd_estimation.config import EstimationConfig, Vec6
from avrd_guidance.config import GuidanceConfig
from avrd_sim.config import ChaseConfig, ImuConfig, TargetConfig
from avrd_vision.config import VisionConfig

__all__ = ["ConfigError", "RunConfig", "Scenario", "assemble", "available", "from_mapping", "load", "parse_set",
           "replace", "resolve_path"]

SCENARIO_DIR = pathlib.Path(__file__).resolve().parents[1] / "scenarios"


@dataclass(frozen=True)
class Scenario:
    name: str = field(default="nominal", metadata={"doc": "label used in bag names and reports"})
    seed: int = field(default=1, metadata={"min": 0, "doc": "one seed for every random stream of the run"})
    profile: Literal["phase3", "phase2"] = field(
        default="phase3", metadata={"doc": "new (phase3) or old (phase2) system"}
    )
    guidance_mode: Literal["paper", "oracle"] = field(
        default="paper", metadata={"doc": "paper: the estimates drive guidance; oracle: truth-fed reference guidance"}
    )
    target: TargetConfig = field(default_factory=TargetConfig)
    chase: ChaseConfig = field(default_factory=ChaseConfig)
    imu: ImuConfig = field(default_factory=ImuConfig)
    vision: VisionConfig = field(default_factory=VisionConfig)
    estimation: EstimationConfig = field(default_factory=EstimationConfig)
    guidance: GuidanceConfig = field(default_factory=GuidanceConfig)
    run: RunConfig = field(default_factory=RunConfig)

    def as_dict(self) -> dict[str, Any]:
        return to_dict(self)


def _vehicle_from_chase(model: VehicleModel, chase: ChaseConfig) -> VehicleModel:
    """Flight software's vehicle model: every unset key takes the chase's (truth) value."""
    return dataclasses.replace(
        model,
        initial_mass_kg=model.initial_mass_kg if model.initial_mass_kg is not None else c.EMPTY_MASS + chase.fuel_kg,
        side_thrust_n=model.side_thrust_n if model.side_thrust_n is not None else chase.side_thrust_n,
        axial_thrust_n=model.axial_thrust_n if model.axial_thrust_n is not None else chase.axial_thrust_n,
    )


def assemble(s: Scenario) -> Scenario:
    """Fill the keys that are defined by other sections (the wiring of the scenario), once, here:

    * ``estimation.vehicle`` and ``guidance.vehicle``: unset keys take the chase's mass and thrust;
    * ``estimation.position.initial_state`` / ``initial_cov_diag`` from the chase's start distribution when
      ``initial_from_scenario`` (INIPAR draws the truth from N(ESTATE, P): one thing, written once).

    The loaded scenario keeps what the user wrote (unset = None); the stages are always built from
    ``assemble(scenario)`` (avrd_bringup.assembly, the runner's node parameter), so a scenario changed after
    loading (``replace``) never carries stale derived values. Idempotent.
    """
    est, gd = s.estimation, s.guidance
    pos = est.position
    if pos.initial_from_scenario:
        ch = s.chase
        pos = dataclasses.replace(
            pos,
            initial_state=cast(Vec6, tuple(ch.initial_position_m) + tuple(ch.initial_velocity_mps)),  # 3 + 3
            initial_cov_diag=cast(Vec6, tuple(max(v * v, 1e-6)
                                              for v in ch.initial_position_sigma_m + ch.initial_velocity_sigma_mps)),
        )
    est = dataclasses.replace(est, position=pos, vehicle=_vehicle_from_chase(est.vehicle, s.chase))
    gd = dataclasses.replace(gd, vehicle=_vehicle_from_chase(gd.vehicle, s.chase))
    return dataclasses.replace(s, estimation=est, guidance=gd)


def _deep_merge_under(defaults: dict[str, Any], data: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(defaults)
    for key, value in data.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _deep_merge_under(out[key], value)
        else:
            out[key] = value
    return out


def resolve_path(name_or_path: str) -> pathlib.Path:
    p = pathlib.Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        return p
    return SCENARIO_DIR / f"{name_or_path}.yaml"


def available() -> list[str]:
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def parse_set(item: str) -> tuple[str, Any]:
    if "=" not in item:
        raise ConfigError(item, "--set takes key=value (e.g. target.tumble_rate_deg_h=2000)")
    key, raw = item.split("=", 1)
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError as exc:
        raise ConfigError(key, f"cannot parse value {raw!r}: {exc}") from None
    return key.strip(), value


def load(name_or_path: str = "nominal", overrides: list[str] | None = None, **top: Any) -> Scenario:
    """Load, override, merge profile defaults and validate. Raises ConfigError naming the field."""
    path = resolve_path(name_or_path)
    if not path.is_file():
        raise ConfigError("scenario", f"no scenario file {str(path)!r} (known: {', '.join(available())})")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ConfigError("scenario", f"{path}: not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError("scenario", f"{path}: expected a mapping at the top level")
    return from_mapping(data, overrides, **top)


def from_mapping(data: dict[str, Any], overrides: list[str] | None = None, **top: Any) -> Scenario:
    data = copy.deepcopy(data)
    for item in overrides or []:
        key, value = parse_set(item)
        set_dotted(data, key, value)
    for key, value in top.items():
        if value is not None:
            data[key] = value
    profile = data.get("profile", "phase3")
    if profile in PROFILE_DEFAULTS:
        data = _deep_merge_under(PROFILE_DEFAULTS[profile], data)
    return build(Scenario, data)


def replace(s: Scenario, **changes: Any) -> Scenario:
    return dataclasses.replace(s, **changes)

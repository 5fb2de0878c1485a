"""The one scenario schema: a YAML file, ``--set key=value`` overrides and profile defaults, validated on load.

Units SI, frames and quaternion order as in avrd_common.quaternion / avrd_common.geometry (REP-103).
Each package owns its section's dataclass; this module composes them and refuses bad input before anything
starts (the CLI exits with status 2 and one message naming the field).

Reading YAML is itself bounded and strict (issue 12), because a scenario file or a ``--set`` value is user input:

* a file larger than :data:`MAX_SCENARIO_BYTES`, not UTF-8 text, or empty is refused before it is parsed (a 100 MB
  file took minutes; a binary one raised ``UnicodeDecodeError``);
* a document whose aliases expand to more than :data:`MAX_YAML_NODES` nodes (an alias bomb: 411 bytes, billions of
  leaves) or that refers to itself is refused between composing and constructing, in time linear in its size;
* a key given twice in one mapping is refused (YAML would silently keep the last one);
* numbers follow YAML 1.2: ``1e9`` and ``2.5E-3`` are floats (YAML 1.1, PyYAML's default, reads them as strings);
* ``name`` is a label (letters, digits, ``.``, ``_``, ``-``; at most 64 characters): it names the bag directory,
  so ``../../tmp/x`` or 300 characters would write outside ``bags/`` or fail half-way.
"""

from __future__ import annotations

import copy
import dataclasses
import pathlib
import re
from dataclasses import dataclass, field
from typing import Any, Literal, cast

import yaml

from avrd_common import constants as c
from avrd_common.faults import FaultsConfig
from avrd_common.profile import PROFILE_DEFAULTS
from avrd_common.run_config import RunConfig
from avrd_common.schema import ConfigError, build, one_line, set_dotted, short_repr, to_dict
from avrd_common.vehicle import VehicleModel
from avrd_estimation.config import EstimationConfig, Vec6
from avrd_guidance.config import GuidanceConfig
from avrd_sim.config import ChaseConfig, ImuConfig, SensorsConfig, TargetConfig
from avrd_vision.config import VisionConfig

__all__ = ["ConfigError", "RunConfig", "Scenario", "assemble", "available", "from_mapping", "load", "parse_set",
           "replace", "resolve_path"]

SCENARIO_DIR = pathlib.Path(__file__).resolve().parents[1] / "scenarios"
MAX_SCENARIO_BYTES = 1 << 20
"""The largest scenario file read (1 MiB; the shipped ones are about 1 kB)."""
MAX_YAML_NODES = 100_000
"""The most nodes a YAML document may have once its aliases are expanded (the shipped scenarios: under 200)."""
NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")
"""``name``: what may name a bag directory (no separator, no leading dot, at most 64 characters)."""


class _Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 floats (``1e9``) and duplicate keys refused (see the module docstring)."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, Any] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":  # merged keys may be overridden: that is the point
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.setdefault(key, key_node.start_mark)
                except TypeError:  # unhashable: the base class says so
                    continue
                if first is not key_node.start_mark:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping", node.start_mark,
                        f"duplicate key {short_repr(key)} (first given on line {first.line + 1})",
                        key_node.start_mark)
        return super().construct_mapping(node, deep=deep)


_Loader.add_implicit_resolver(  # YAML 1.2 core schema: an exponent needs neither a dot nor a sign
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+.0123456789"),
)


def _expanded_size(root: yaml.Node, source: str) -> int:
    """Nodes of the document with every alias expanded (memoised: linear in the composed graph); raises
    ConfigError past MAX_YAML_NODES or on a recursive alias."""
    sizes: dict[int, int] = {}
    active: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, children_done = stack.pop()
        key = id(node)
        if children_done:
            active.discard(key)
            total = 1 + sum(sizes[id(c)] for c in _children(node))
            if total > MAX_YAML_NODES:
                raise ConfigError("scenario", f"{source}: YAML document too large once its aliases are expanded "
                                              f"(more than {MAX_YAML_NODES} nodes; line {node.start_mark.line + 1})")
            sizes[key] = total
            continue
        if key in sizes:
            continue
        if key in active:
            raise ConfigError("scenario", f"{source}: recursive YAML alias (line {node.start_mark.line + 1})")
        active.add(key)
        stack.append((node, True))
        stack.extend((c, False) for c in _children(node) if id(c) not in sizes)
    return sizes[id(root)]


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    return []


def _yaml_problem(exc: yaml.YAMLError) -> str:
    """PyYAML's message without its multi-line source excerpt: the problem and where."""
    if isinstance(exc, yaml.MarkedYAMLError) and exc.problem:
        mark = exc.problem_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        return one_line(f"{exc.problem}{where}", 300)
    return one_line(str(exc), 300)


def parse_yaml(text: str, source: str) -> Any:
    """One YAML document with :class:`_Loader`, its expanded size checked before it is constructed; every
    failure is a one-line ConfigError on ``scenario`` naming ``source``."""
    loader = None
    try:
        loader = _Loader(text)  # the reader refuses control characters right here
        node = loader.get_single_node()
        if node is None:
            return None
        _expanded_size(node, source)
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        raise ConfigError("scenario", f"{source}: not valid YAML: {_yaml_problem(exc)}") from None
    except RecursionError:
        raise ConfigError("scenario", f"{source}: YAML nested too deeply") from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits (Python's int parsing limit)
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError("scenario", f"{source}: cannot read a value: {one_line(str(exc), 200)}") from None
    finally:
        if loader is not None:
            loader.dispose()


@dataclass(frozen=True)
class Scenario:
    name: str = field(default="nominal", metadata={"doc": "label used in bag names and reports"})
    seed: int = field(default=1, metadata={"min": 0, "doc": "one seed for every random stream of the run"})
    profile: Literal["phase3", "phase2", "modern"] = field(
        default="phase3", metadata={"doc": "new (phase3) or old (phase2) system of the report, or modern (phase3 "
                                           "with this project's improvements: avrd_common/profile.py)"}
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
    faults: FaultsConfig = field(default_factory=FaultsConfig)
    sensors: SensorsConfig = field(default_factory=SensorsConfig)

    def validate(self, path: str) -> None:
        if not NAME_RE.fullmatch(self.name):
            raise ConfigError("name", "must be a label of at most 64 letters, digits, '.', '_' or '-', starting with "
                                      f"a letter or digit (it names the bag directory), got {short_repr(self.name)}")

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


def resolve_path(name_or_path: str, cwd: pathlib.Path | str | None = None) -> pathlib.Path:
    """A scenario name (a file of the scenarios folder) or a path; a relative path is taken from ``cwd`` (default:
    the process's; the CLI passes the directory ``./avrd`` was called from)."""
    p = pathlib.Path(name_or_path).expanduser()
    if not p.is_absolute() and cwd is not None:
        p = pathlib.Path(cwd) / p
    if p.suffix in (".yaml", ".yml") or "/" in name_or_path or p.exists():
        return p
    return SCENARIO_DIR / f"{name_or_path}.yaml"


def available() -> list[str]:
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def parse_set(item: str) -> tuple[str, Any]:
    if "=" not in item:
        raise ConfigError(item, "--set takes key=value (e.g. target.tumble_rate_deg_h=2000)")
    key, raw = item.split("=", 1)
    key = key.strip()
    try:
        value = parse_yaml(raw, "--set") if raw.strip() else ""
    except ConfigError as exc:
        raise ConfigError(key, f"cannot parse value {short_repr(raw)}: {str(exc).split(': ', 2)[-1]}") from None
    return key, value


def read_scenario_file(path: pathlib.Path) -> dict[str, Any]:
    """The mapping of a scenario file, after the size, encoding, emptiness and YAML checks (ConfigError)."""
    shown = short_repr(str(path))
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_SCENARIO_BYTES + 1)
    except OSError as exc:
        raise ConfigError("scenario", f"cannot read {shown}: {exc.strerror}") from None
    if len(raw) > MAX_SCENARIO_BYTES:
        raise ConfigError("scenario", f"{shown} is larger than {MAX_SCENARIO_BYTES // 1024} KiB: not a scenario file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError("scenario", f"{shown} is not a text file (not UTF-8 at byte {exc.start})") from None
    data = parse_yaml(text, shown)
    if data is None:
        raise ConfigError("scenario", f"{shown} is empty (an empty mapping, {{}}, means every default)")
    if not isinstance(data, dict):
        raise ConfigError("scenario", f"{shown}: expected a mapping at the top level, got {type(data).__name__}")
    return data


def load(name_or_path: str = "nominal", overrides: list[str] | None = None, *, cwd: pathlib.Path | str | None = None,
         **top: Any) -> Scenario:
    """Load, override, merge profile defaults and validate. Raises ConfigError naming the field.

    ``cwd``: where a relative path is taken from (default: the process's working directory)."""
    path = resolve_path(name_or_path, cwd)
    if not path.is_file():
        raise ConfigError("scenario", f"no scenario file {short_repr(str(path))} (known: {', '.join(available())})")
    return from_mapping(read_scenario_file(path), overrides, **top)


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

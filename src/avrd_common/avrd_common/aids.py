"""Several docking aids on the target (issue 13 §1): where each is, which way it faces, its lamps.

The report's conclusion (§III.B): the docking aid rotates out of view before the chase gets close; "if multiple
docking aids were provided, the system could always get a position update". An aid here is today's three-lamp
pattern (:data:`avrd_common.geometry.LAMPS`) mounted in the aid's own frame: its x axis the outward normal, its z
axis the "up" of the pattern (the raised centre lamp's side), its origin the mount point on the target's surface.
The docking-face aid is that frame at (4.55, 0, 0) with the target's own axes, so its lamps are ``LAMPS`` exactly.

**Identification, unambiguous by construction** (a cooperative target, as the report's aid is): the flight
software commands one aid per cycle to flash its 2, 1, 3, 2 sequence (``avrd_vision.core.measure``: the aid most
squarely facing the camera by the filters' prior; without a prior it cycles through the aids), the target lights
only that aid (the camera model renders only its lamps) and the measurement names it. No image ever holds lamps of
two aids, so nothing about the image has to tell them apart; a second pattern or a flash code would have to
survive noise and partial views, a command does not.

``target.aid_set`` names a preset (:data:`AID_SETS`); ``target.aids``, when not empty, replaces it. Aid 0 is the
docking-face aid: the lamp faults (``faults.dead_lamps``, ``dim_lamps_factor``) apply to it only.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from .geometry import LAMPS, TARGET_HALF_LENGTH, TARGET_RADIUS, Geometry
from .schema import ConfigError, build

Vec3 = tuple[float, float, float]
AidSetName = Literal["single", "ldef"]

DOCKING_FACE_MOUNT: Vec3 = (TARGET_HALF_LENGTH, 0.0, 0.0)
"""The docking-face aid's mount point: the centre of the +x end face (the pattern's offsets are from here)."""
PATTERN = LAMPS - np.asarray(DOCKING_FACE_MOUNT)
"""The three-lamp pattern in an aid's own frame (x the normal, z the pattern's up): today's lamps, relative to the
docking face's centre. Row i−1 is lamp i."""


@dataclass(frozen=True)
class AidSpec:
    """One docking aid, in target body coordinates."""

    centre_m: Vec3 = field(default=DOCKING_FACE_MOUNT, metadata={
        "doc": "mount point of the aid's frame (its lamps offset from it by the three-lamp pattern), target axes, m"})
    normal: Vec3 = field(default=(1.0, 0.0, 0.0), metadata={
        "doc": "outward normal (the aid's x axis; seen only within vision's 80° of it), target axes"})
    up: Vec3 = field(default=(0.0, 0.0, 1.0), metadata={
        "doc": "the pattern's up (the aid's z axis, the raised centre lamp's side), target axes; not along the normal"})
    pattern: Literal["three_lamp"] = field(default="three_lamp", metadata={
        "doc": "lamp pattern: three_lamp (lamps 1, 2, 3 of the docking aid, in the aid's frame)"})

    def validate(self, path: str) -> None:
        n, u = np.asarray(self.normal, dtype=float), np.asarray(self.up, dtype=float)
        if np.linalg.norm(n) < 1e-9:
            raise ConfigError(f"{path}.normal", "must not be zero")
        scale = float(np.linalg.norm(n)) * max(float(np.linalg.norm(u)), 1e-9)
        if float(np.linalg.norm(np.cross(n, u))) < 1e-6 * scale:
            raise ConfigError(f"{path}.up", "must not be zero or along the normal")

    def frame(self) -> np.ndarray:
        """(3, 3) aid → target body rotation: columns x (normal), y = z × x, z (up made orthogonal to x)."""
        x = np.asarray(self.normal, dtype=float)
        x = x / np.linalg.norm(x)
        z = np.asarray(self.up, dtype=float)
        z = z - (z @ x) * x
        z = z / np.linalg.norm(z)
        return np.column_stack([x, np.cross(z, x), z])

    def lamps(self) -> np.ndarray:
        """(3, 3) lamp positions h_t of lamps 1, 2, 3 in target axes."""
        return np.asarray(self.centre_m, dtype=float) + PATTERN @ self.frame().T


DOCKING_FACE_AID = AidSpec()
"""Today's aid: the three lamps on the +x (docking) face."""


def _side(normal: Vec3, axial_m: float = -1.3) -> AidSpec:
    """An aid on the cylinder's side facing ``normal`` (a unit vector across x), pattern up along +x: its lamps at
    x = axial + 1.0 to 1.6 (about mid-length), 0.05 m proud of the surface at the mount and ±1 m round the side."""
    centre = (axial_m, TARGET_RADIUS * normal[1], TARGET_RADIUS * normal[2])
    return AidSpec(centre_m=centre, normal=normal, up=(1.0, 0.0, 0.0))


AID_SETS: dict[str, tuple[AidSpec, ...]] = {
    "single": (DOCKING_FACE_AID,),
    "ldef": (
        DOCKING_FACE_AID,
        # a second docking-face aid: the face seen head-on on final approach is where a lamp failure hurts most (the
        # side aids are edge-on from the docking axis). The pattern turned 180° about x and mounted 2.6 m up, so its
        # lamps interleave with the first aid's in the upper half (lamps 1, 3 at z = 1.6, lamp 2 at z = 1.0, all
        # 0.6 m from the first aid's): near the camera's line (1.2 m above the chase axis), where the short lens
        # still sees it in the last metres; a copy below the probe leaves the 80° field inside ≈ 3 m
        AidSpec(centre_m=(TARGET_HALF_LENGTH, 0.0, 2.6), normal=(1.0, 0.0, 0.0), up=(0.0, 0.0, -1.0)),
        AidSpec(centre_m=(-TARGET_HALF_LENGTH, 0.0, 0.0), normal=(-1.0, 0.0, 0.0), up=(0.0, 0.0, 1.0)),  # aft face
        _side((0.0, 0.0, 1.0)), _side((0.0, 0.0, -1.0)),  # +z, −z: seen as a pitch tumble turns the docking face
        _side((0.0, 1.0, 0.0)), _side((0.0, -1.0, 0.0)),  # +y, −y: a yaw tumble
    ),
}
"""Presets for ``target.aid_set``. ``ldef``: 7 aids — the docking face (two: the report's and an inverted copy
interleaved with it), the aft face, and four round the side at mid-length (±z: seen as a pitch tumble turns the
docking face away; ±y: a yaw tumble). Every face a principal-axis tumble turns toward the chase carries one, so
from any direction at least one aid is within 80° of facing the camera."""


def resolve_aids(aid_set: str, aids: tuple[AidSpec, ...] = ()) -> tuple[AidSpec, ...]:
    """The aids on the target: ``aids`` when not empty, else the preset ``aid_set``."""
    if aids:
        return tuple(aids)
    return AID_SETS[aid_set]


def aids_of(target: Mapping[str, Any]) -> tuple[AidSpec, ...]:
    """The aids of a validated scenario's ``target`` mapping (what a flight-software node reads: the aids are a
    known design of the cooperative target, as the lamp positions always were)."""
    specs = tuple(build(AidSpec, a, f"target.aids.{i}") for i, a in enumerate(target["aids"]))
    return resolve_aids(str(target["aid_set"]), specs)


def aid_geometry(base: Geometry, spec: AidSpec) -> Geometry:
    """``base`` with its lamps and aid normal replaced by the aid's (the docking-face aid: ``base`` itself, so the
    single-aid system computes exactly what it always did)."""
    if spec == DOCKING_FACE_AID:
        return base
    n = np.asarray(spec.normal, dtype=float)
    return dataclasses.replace(base, lamps=spec.lamps(), aid_normal=n / np.linalg.norm(n))


def aid_geometries(base: Geometry, aids: tuple[AidSpec, ...]) -> tuple[Geometry, ...]:
    """One :class:`Geometry` per aid (index = aid id)."""
    return tuple(aid_geometry(base, a) for a in aids)

"""Foxglove visuals of the truth: transforms and markers (pure construction of ROS messages, no state)."""

from __future__ import annotations

import copy

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point, Pose
from sensor_msgs.msg import CompressedImage
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray, MeshFile

from avrd_common import geometry as geo
from avrd_ros.msg_convert import header, new_message, quat, vec3, wire_restamped

Z_TO_X = (0.0, float(np.sin(np.pi / 4)), 0.0, float(np.cos(np.pi / 4)))  # marker cylinders lie along z


def _point(p) -> Point:
    return new_message(Point, x=float(p[0]), y=float(p[1]), z=float(p[2]))


def _pose(position=(0.0, 0.0, 0.0), orientation=(0.0, 0.0, 0.0, 1.0)) -> Pose:
    return new_message(Pose, position=_point(position), orientation=quat(orientation))


def _marker(ns: str, mid: int, frame: str, kind: int, color, scale, t: float = 0.0, pose: Pose | None = None,
            points=()) -> Marker:
    """A Marker with every field given (avrd_ros.msg_convert.new_message), so the sim publishes it through
    ``mc.wire`` like its other messages: the same message, serialised by rosbags (zeroed padding, no conversion by
    rclpy)."""
    return new_message(
        Marker, header=header(t, frame), ns=ns, id=mid, type=kind, action=Marker.ADD, pose=pose or _pose(),
        scale=vec3(scale), color=new_message(ColorRGBA, r=float(color[0]), g=float(color[1]), b=float(color[2]),
                                             a=float(color[3])),
        lifetime=new_message(Duration, sec=0, nanosec=0), frame_locked=True, points=[_point(p) for p in points],
        colors=[], texture_resource="", texture=new_message(CompressedImage, header=header(0.0, ""), format="",
                                                            data=[]),
        uv_coordinates=[], text="", mesh_resource="", mesh_file=new_message(MeshFile, filename="", data=[]),
        mesh_use_embedded_materials=False)


def scene_markers(g: geo.Geometry, t: float = 0.0) -> MarkerArray:
    """Target cylinder, docking fixtures, lamps, chase cube, camera and the 60 m depth-cue cube of Figs IV-1..5."""
    probe_len = float(g.target_docking_tip[0] - g.target_half_length)
    chase_probe_len = float(g.chase_docking_tip[0] - g.chase_half_size[0])
    c = np.array([[x, y, z] for x in (-30, 30) for y in (-30, 30) for z in (-30, 30)], dtype=float)
    edges = [(i, j) for i in range(8) for j in range(i + 1, 8) if np.count_nonzero(c[i] != c[j]) == 1]
    ms = [
        _marker("target", 0, "target", Marker.CYLINDER, (0.75, 0.75, 0.8, 0.9),
                (2 * g.target_radius, 2 * g.target_radius, 2 * g.target_half_length), t, _pose(orientation=Z_TO_X)),
        _marker("target", 1, "target", Marker.CYLINDER, (0.9, 0.6, 0.1, 1.0), (0.15, 0.15, probe_len), t,
                _pose((g.target_half_length + probe_len / 2, 0.0, 0.0), Z_TO_X)),
        _marker("target", 2, "target", Marker.SPHERE_LIST, (1.0, 1.0, 0.2, 1.0), (0.2, 0.2, 0.2), t, points=g.lamps),
        _marker("chase", 0, "chase", Marker.CUBE, (0.3, 0.5, 0.9, 0.9), 2 * g.chase_half_size, t),
        _marker("chase", 1, "chase", Marker.CYLINDER, (0.9, 0.6, 0.1, 1.0), (0.12, 0.12, chase_probe_len), t,
                _pose((float(g.chase_docking_tip[0] + g.chase_half_size[0]) / 2, 0.0, 0.0), Z_TO_X)),
        _marker("chase", 2, "camera", Marker.ARROW, (0.2, 1.0, 0.2, 1.0), (1.0, 0.08, 0.08), t),
        _marker("scene", 0, "primary", Marker.LINE_LIST, (0.6, 0.6, 0.6, 0.6), (0.1, 0.0, 0.0), t,
                points=[c[k] for e in edges for k in e]),
    ]
    return new_message(MarkerArray, markers=ms)


PATH_EVERY_CYCLES = 5
"""The chase's path is published every this many cycles (and once, whole, at the end of the run)."""


def path_marker(t: float, points: list[np.ndarray], marker_id: int = 0) -> Marker:
    """A LINE_STRIP of ``points`` in the primary frame, namespace ``path``.

    The sim sends the path as *segments*: every :data:`PATH_EVERY_CYCLES` cycles the points since the previous
    segment (its last point repeated, so the strips join) under a fresh ``marker_id`` (1, 2, ...), which a viewer
    keeps beside the earlier ones, and at the end the whole path once under id 0. The bag grows linearly with the
    run: re-sending the whole path every 5 cycles made it grow with the square of the run's length (14.4 of
    29.7 MB at 3000 s, issue 12). After a seek, Foxglove shows the segments from there on; the final message
    holds the whole path.
    """
    return _marker("path", marker_id, "primary", Marker.LINE_STRIP, (0.3, 0.8, 1.0, 1.0), (0.15, 0.0, 0.0), t,
                   points=points)


AID_COLOR = (1.0, 1.0, 0.2, 0.35)
"""Every docking aid's lamps, dimmed (issue 13: several aids); the one in use is drawn over it bright."""
AID_IN_USE_COLOR = (0.1, 1.0, 0.3, 1.0)


def aid_markers(aid_lamps: list[np.ndarray], t: float = 0.0) -> MarkerArray:
    """Every aid's three lamps (target frame; namespace ``aids``, id = aid id): the scene shows each aid where it is
    mounted, not only the docking face's (:func:`scene_markers` draws those in ``target``/2)."""
    return new_message(MarkerArray, markers=[
        _marker("aids", i, "target", Marker.SPHERE_LIST, AID_COLOR, (0.25, 0.25, 0.25), t,
                points=np.asarray(lamps, dtype=float))
        for i, lamps in enumerate(aid_lamps)])


def aid_in_use_marker(aid_lamps: list[np.ndarray], aid: int, valid: bool, t: float) -> Marker:
    """The aid the flight software commanded this cycle (``NavMeasurement.aid``), bright over its dimmed copy
    (namespace ``aid_in_use``, one id, replaced each cycle): green when its measurement was valid, red when not."""
    color = AID_IN_USE_COLOR if valid else (1.0, 0.2, 0.2, 1.0)
    points = np.asarray(aid_lamps[aid], dtype=float) if 0 <= aid < len(aid_lamps) else ()
    return _marker("aid_in_use", 0, "target", Marker.SPHERE_LIST, color, (0.4, 0.4, 0.4), t, points=points)


class AidInUseMarkers:
    """:func:`aid_in_use_marker` for one run's aids, each (aid, valid) built once and then re-stamped: only the stamp
    changes from cycle to cycle, and a marker of ~20 nested messages costs ~0.1 ms a cycle to build. Returns a
    shallow copy with its own header, in whichever classes the first build used (generated or, inside ``mc.wire``,
    rosbags'): call it the same way every time."""

    def __init__(self, aid_lamps: list[np.ndarray]) -> None:
        self.aid_lamps = aid_lamps
        self._built: dict[tuple[int, bool], Marker] = {}
        self._wired: dict[tuple[int, bool], bytes] = {}

    def wire(self, aid: int, valid: bool, t: float) -> bytes:
        """The marker serialised (``mc.wire``): each (aid, valid) built and serialised once, then re-stamped bytes
        (``mc.wire_restamped``)."""
        return wire_restamped(self._wired, (aid, valid), t, aid_in_use_marker, self.aid_lamps, aid, valid, t)

    def __call__(self, aid: int, valid: bool, t: float) -> Marker:
        base = self._built.get((aid, valid))
        if base is None:
            base = self._built[(aid, valid)] = aid_in_use_marker(self.aid_lamps, aid, valid, t)
        marker = copy.copy(base)
        marker.header = header(t, base.header.frame_id)
        return marker

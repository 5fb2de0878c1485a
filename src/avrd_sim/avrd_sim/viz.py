"""Foxglove visuals of the truth: transforms and markers (pure construction of ROS messages, no state)."""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point, Pose, Quaternion, TransformStamped, Vector3
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from avrd_common import geometry as geo
from avrd_ros.msg_convert import header, quat, stamp

Z_TO_X = Quaternion(
    x=0.0, y=float(np.sin(np.pi / 4)), z=0.0, w=float(np.cos(np.pi / 4))
)  # marker cylinders lie along z


def transform(t: float, parent: str, child: str, position, attitude) -> TransformStamped:
    msg = TransformStamped()
    msg.header = header(t, parent)
    msg.child_frame_id = child
    msg.transform.translation = Vector3(x=float(position[0]), y=float(position[1]), z=float(position[2]))
    msg.transform.rotation = quat(attitude)
    return msg


def _marker(ns: str, mid: int, frame: str, kind: int, color, scale, pose: Pose | None = None) -> Marker:
    m = Marker()
    m.header.frame_id = frame
    m.ns, m.id, m.type, m.action = ns, mid, kind, Marker.ADD
    m.pose = pose or Pose(orientation=Quaternion(w=1.0))
    m.scale = Vector3(x=float(scale[0]), y=float(scale[1]), z=float(scale[2]))
    m.color = ColorRGBA(r=float(color[0]), g=float(color[1]), b=float(color[2]), a=float(color[3]))
    m.frame_locked = True
    return m


def scene_markers(g: geo.Geometry, t: float = 0.0) -> MarkerArray:
    """Target cylinder, docking fixtures, lamps, chase cube, camera and the 60 m depth-cue cube of Figs IV-1..5."""
    s = stamp(t)
    ms: list[Marker] = []
    body = _marker(
        "target",
        0,
        "target",
        Marker.CYLINDER,
        (0.75, 0.75, 0.8, 0.9),
        (2 * g.target_radius, 2 * g.target_radius, 2 * g.target_half_length),
        Pose(orientation=Z_TO_X),
    )
    ms.append(body)
    probe_len = float(g.target_docking_tip[0] - g.target_half_length)
    probe = Pose(orientation=Z_TO_X)
    probe.position = Point(x=g.target_half_length + probe_len / 2, y=0.0, z=0.0)
    ms.append(_marker("target", 1, "target", Marker.CYLINDER, (0.9, 0.6, 0.1, 1.0), (0.15, 0.15, probe_len), probe))
    lamps = _marker("target", 2, "target", Marker.SPHERE_LIST, (1.0, 1.0, 0.2, 1.0), (0.2, 0.2, 0.2))
    lamps.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in g.lamps]
    ms.append(lamps)
    ms.append(_marker("chase", 0, "chase", Marker.CUBE, (0.3, 0.5, 0.9, 0.9), 2 * g.chase_half_size))
    tip = Pose(orientation=Z_TO_X)
    tip.position = Point(x=float(g.chase_docking_tip[0] + g.chase_half_size[0]) / 2, y=0.0, z=0.0)
    ms.append(
        _marker(
            "chase",
            1,
            "chase",
            Marker.CYLINDER,
            (0.9, 0.6, 0.1, 1.0),
            (0.12, 0.12, float(g.chase_docking_tip[0] - g.chase_half_size[0])),
            tip,
        )
    )
    ms.append(_marker("chase", 2, "camera", Marker.ARROW, (0.2, 1.0, 0.2, 1.0), (1.0, 0.08, 0.08)))
    cube = _marker("scene", 0, "primary", Marker.LINE_LIST, (0.6, 0.6, 0.6, 0.6), (0.1, 0.0, 0.0))
    c = np.array([[x, y, z] for x in (-30, 30) for y in (-30, 30) for z in (-30, 30)], dtype=float)
    edges = [(i, j) for i in range(8) for j in range(i + 1, 8) if np.count_nonzero(c[i] != c[j]) == 1]
    cube.points = [Point(x=c[k][0], y=c[k][1], z=c[k][2]) for e in edges for k in e]
    ms.append(cube)
    for m in ms:
        m.header.stamp = s
    return MarkerArray(markers=ms)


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
    m = _marker("path", marker_id, "primary", Marker.LINE_STRIP, (0.3, 0.8, 1.0, 1.0), (0.15, 0.0, 0.0))
    m.header.stamp = stamp(t)
    m.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in points]
    return m


AID_COLOR = (1.0, 1.0, 0.2, 0.35)
"""Every docking aid's lamps, dimmed (issue 13: several aids); the one in use is drawn over it bright."""
AID_IN_USE_COLOR = (0.1, 1.0, 0.3, 1.0)


def aid_markers(aid_lamps: list[np.ndarray], t: float = 0.0) -> MarkerArray:
    """Every aid's three lamps (target frame; namespace ``aids``, id = aid id): the scene shows each aid where it is
    mounted, not only the docking face's (:func:`scene_markers` draws those in ``target``/2)."""
    ms = []
    for i, lamps in enumerate(aid_lamps):
        m = _marker("aids", i, "target", Marker.SPHERE_LIST, AID_COLOR, (0.25, 0.25, 0.25))
        m.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in np.asarray(lamps, dtype=float)]
        m.header.stamp = stamp(t)
        ms.append(m)
    return MarkerArray(markers=ms)


def aid_in_use_marker(aid_lamps: list[np.ndarray], aid: int, valid: bool, t: float) -> Marker:
    """The aid the flight software commanded this cycle (``NavMeasurement.aid``), bright over its dimmed copy
    (namespace ``aid_in_use``, one id, replaced each cycle): green when its measurement was valid, red when not."""
    color = AID_IN_USE_COLOR if valid else (1.0, 0.2, 0.2, 1.0)
    m = _marker("aid_in_use", 0, "target", Marker.SPHERE_LIST, color, (0.4, 0.4, 0.4))
    if 0 <= aid < len(aid_lamps):
        m.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in np.asarray(aid_lamps[aid], dtype=float)]
    m.header.stamp = stamp(t)
    return m

"""The topic graph, written down once: the nodes, the recorder and the README table all read this.

Pure data (strings only), so it can be imported without ROS.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Topic:
    name: str
    type: str  # ROS 2 type name, pkg/msg/Name
    publisher: str
    subscribers: tuple[str, ...]
    when: str


CLOCK = "/clock"
CYCLE_TRUTH = "/avrd/truth/cycle"
CHASE_TRUTH = "/avrd/truth/chase"
TARGET_TRUTH = "/avrd/truth/target"
CAMERA_IMAGE = "/avrd/camera/image/compressed"
CAMERA_INFO = "/avrd/camera/camera_info"
CENTROIDS = "/avrd/vision/centroids"
MEASUREMENT = "/avrd/vision/measurement"
POSITION_ESTIMATE = "/avrd/estimation/position"
ATTITUDE_ESTIMATE = "/avrd/estimation/attitude"
THRUSTER_COMMAND = "/avrd/guidance/command"
GUIDANCE_STATUS = "/avrd/guidance/status"
RUN_STATUS = "/avrd/run/status"
RF = "/avrd/sensors/rf"
ACCELEROMETER = "/avrd/sensors/accelerometer"
TF_TARGET = "/avrd/tf/target"
TF_CHASE = "/avrd/tf/chase"
TF_CAMERA = "/avrd/tf/camera"
MARKERS = "/avrd/markers"
PATH_MARKER = "/avrd/markers/path"
AID_MARKER = "/avrd/markers/aid"

SIM, VISION, POSITION, ATTITUDE, GUIDANCE, RECORDER = (
    "sim_node",
    "vision_node",
    "position_filter_node",
    "attitude_filter_node",
    "guidance_node",
    "recorder",
)

GRAPH: tuple[Topic, ...] = (
    Topic(CLOCK, "rosgraph_msgs/msg/Clock", SIM, ("all nodes", RECORDER), "each cycle, at the thruster command change"),
    Topic(
        CYCLE_TRUTH,
        "avrd_msgs/msg/CycleTruth",
        SIM,
        (VISION, GUIDANCE + " (oracle)", RECORDER),
        "each cycle, at its first flash: truth at the 4 flashes, IMU at the 4th, lens",
    ),
    Topic(CHASE_TRUTH, "avrd_msgs/msg/ChaseState", SIM, (RECORDER,), "each cycle, at the measurement epoch"),
    Topic(TARGET_TRUTH, "avrd_msgs/msg/TargetState", SIM, (RECORDER,), "each cycle, at the measurement epoch"),
    Topic(CENTROIDS, "avrd_msgs/msg/LampCentroids", VISION, (RECORDER,), "each cycle: the 4 flashes' centroids"),
    Topic(
        MEASUREMENT,
        "avrd_msgs/msg/NavMeasurement",
        VISION,
        (POSITION, ATTITUDE, GUIDANCE, SIM, RECORDER),
        "each cycle (valid or not), stamped at the 4th flash",
    ),
    Topic(RF, "avrd_msgs/msg/RangeDirection", SIM, (POSITION, RECORDER),
          "each cycle (when `sensors.rf.enabled`), stamped at the 4th flash: RF range and direction"),
    Topic(ACCELEROMETER, "avrd_msgs/msg/VelocityIncrement", SIM, (POSITION, RECORDER),
          "each cycle (when `sensors.accelerometer.enabled`), stamped at the 4th flash: thrust Δv, Δp since the "
          "previous one"),
    Topic(
        CAMERA_IMAGE,
        "sensor_msgs/msg/CompressedImage",
        VISION,
        (RECORDER,),
        "every `run.image_every_cycles` cycles (PNG of the 4th flash), after the measurement",
    ),
    Topic(CAMERA_INFO, "sensor_msgs/msg/CameraInfo", VISION, (RECORDER,), "with each image"),
    Topic(
        POSITION_ESTIMATE,
        "avrd_msgs/msg/PositionEstimate",
        POSITION,
        (GUIDANCE, VISION + " (pose prior, next cycle)", SIM, RECORDER),
        "each cycle, after the measurement: estimate at the epoch",
    ),
    Topic(
        ATTITUDE_ESTIMATE,
        "avrd_msgs/msg/AttitudeEstimate",
        ATTITUDE,
        (GUIDANCE, VISION + " (pose prior, next cycle)", SIM, RECORDER),
        "each cycle (when the attitude filter runs: not phase2), after the measurement",
    ),
    Topic(
        THRUSTER_COMMAND,
        "avrd_msgs/msg/ThrusterCommand",
        GUIDANCE,
        (SIM, POSITION, ATTITUDE, RECORDER),
        "each cycle, once its inputs are in: closes the lockstep cycle",
    ),
    Topic(GUIDANCE_STATUS, "avrd_msgs/msg/GuidanceStatus", GUIDANCE, (RECORDER,), "each cycle, with the command"),
    Topic(RUN_STATUS, "avrd_msgs/msg/RunStatus", SIM, ("runner", RECORDER), "each cycle, and once at the end"),
    Topic(TF_TARGET, "geometry_msgs/msg/TransformStamped", SIM, (RECORDER,), "each cycle: primary → target"),
    Topic(TF_CHASE, "geometry_msgs/msg/TransformStamped", SIM, (RECORDER,), "each cycle: primary → chase"),
    Topic(TF_CAMERA, "geometry_msgs/msg/TransformStamped", SIM, (RECORDER,), "each cycle: chase → camera"),
    Topic(
        MARKERS,
        "visualization_msgs/msg/MarkerArray",
        SIM,
        (RECORDER,),
        "once at start (transient local): target body, lamps, fixtures, chase body, 60 m cube, every docking aid's "
        "lamps (dimmed)",
    ),
    Topic(AID_MARKER, "visualization_msgs/msg/Marker", SIM, (RECORDER,),
          "each cycle, as it closes: the lamps of the aid measured (green: valid measurement, red: not)"),
    Topic(PATH_MARKER, "visualization_msgs/msg/Marker", SIM, (RECORDER,),
          "every 5 cycles: the path's newest segment (a fresh id); at the end: the whole path"),
)
BY_NAME = {t.name: t for t in GRAPH}


def markdown_table() -> str:
    rows = ["| topic | type | publisher | subscribers | when |", "|---|---|---|---|---|"]
    rows += [f"| `{t.name}` | `{t.type}` | {t.publisher} | {', '.join(t.subscribers)} | {t.when} |" for t in GRAPH]
    return "\n".join(rows)

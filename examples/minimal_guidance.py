"""A guidance node of your own for AVRD, in one file: rclpy and the avrd_msgs messages, nothing else of the project.

Run it in the slot ``./avrd run --external guidance`` leaves free, with the environment of the ``join:`` line that
command prints (docs/node-contract.md is the contract this file keeps)::

    ./avrd run --external guidance --scenario short_oracle --guidance paper      # prints "join: ROS_DOMAIN_ID=..."
    env ROS_DOMAIN_ID=... (the rest of the join line) ./avrd exec python examples/minimal_guidance.py

What it does each decision cycle k, and why that is all the lockstep asks:

1. **Gate by cycle.** It keeps the messages of each cycle apart by their ``cycle`` field and acts on cycle k only
   when the three inputs of the built-in guidance are in: the vision's ``NavMeasurement`` k (its IMU sample gives
   the chase attitude), the position filter's ``PositionEstimate`` k and the attitude filter's ``AttitudeEstimate``
   k (``--no-attitude`` for a scenario without that filter, e.g. ``--profile phase2``). Delivery order between
   topics is not guaranteed; the cycle number is.
2. **Steer.** A deliberately simple law, no anticipation, no attitude control: the goal is the chase position
   whose docking fixture touches the target's (the port is on the target's +x face; its axis comes from the
   attitude estimate, or the line of sight while that is not valid). It removes the lateral offset from the
   docking axis first, and closes along the axis at a speed that falls with the distance (0.5 m/s far out,
   0.04 m/s at contact). The velocity error becomes thruster pulses in the chase body axes: thruster 1 (+x) or
   14 (-x), the pairs 2+3 (+y), 4+5 (-y), 6+7 (+z), 8+9 (-z): pairs that give a force without a torque, so the
   chase keeps the attitude it starts with (boresight on the target).
3. **Answer.** It publishes one ``ThrusterCommand`` with ``cycle = k``, stamped at the thruster command change
   (the measurement epoch + 19/30 s) — that closes cycle k: the sim propagates and starts cycle k+1 — and one
   ``GuidanceStatus`` for the recording. Publishers and subscribers use the run's QoS (reliable,
   transient-local, keep last 1000): a volatile publisher would not match the graph's transient-local readers.

It stops by itself when the run's final ``RunStatus`` arrives (exit 0), or after ``--idle-timeout`` s without any
input (exit 1: no run to join, or the run died). It need not dock well; with a still target 25 m out it docks.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from avrd_msgs.msg import AttitudeEstimate, GuidanceStatus, NavMeasurement, PositionEstimate, RunStatus, ThrusterCommand

# --- the contract (docs/node-contract.md) ------------------------------------------------------------------------
QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
MEASUREMENT, POSITION, ATTITUDE = "/avrd/vision/measurement", "/avrd/estimation/position", "/avrd/estimation/attitude"
COMMAND, STATUS, RUN_STATUS = "/avrd/guidance/command", "/avrd/guidance/status", "/avrd/run/status"
COMMAND_AFTER_MEASUREMENT_NS = 633_333_333  # the command change is 19/30 s after the measurement epoch
LENS_SWITCH_RANGE_M = 15.0  # long lens (10 deg) beyond, short lens (80 deg) inside
N_THRUSTERS = 14

# --- the vehicles (the project's geometry; README "Frames and conventions") --------------------------------------
TARGET_DOCKING_TIP = (5.15, 0.0, 0.0)  # target axes: the probe on the +x face
CHASE_DOCKING_TIP_X = 1.5  # chase axes: the fixture 1.5 m ahead of the centre of mass, along +x
AXIAL_FORCE_N, SIDE_FORCE_N = 360.0, 160.0  # phase3 (phase2's side thrusters give 45 N)
MASS_KG = 2000.0  # initial mass; the fuel burnt in a short approach is a few kg
# body axis -> (thrusters for +, thrusters for -) as 0-based indices, and the force of one of them
PULSES = {0: (([0], AXIAL_FORCE_N), ([13], AXIAL_FORCE_N)),
          1: (([1, 2], SIDE_FORCE_N), ([3, 4], SIDE_FORCE_N)),
          2: (([5, 6], SIDE_FORCE_N), ([7, 8], SIDE_FORCE_N))}
MAX_PULSE_S = 1.0
DEADBAND_MPS = 0.003


def dcm(q) -> list[list[float]]:
    """A(q), primary -> body, for q = (x, y, z, w) (scalar last), the body's attitude in the primary frame."""
    x, y, z, w = q
    d = w * w - x * x - y * y - z * z
    return [[d + 2 * x * x, 2 * (x * y + w * z), 2 * (x * z - w * y)],
            [2 * (x * y - w * z), d + 2 * y * y, 2 * (y * z + w * x)],
            [2 * (x * z + w * y), 2 * (y * z - w * x), d + 2 * z * z]]


def mul(a, v):
    return [sum(a[i][j] * v[j] for j in range(3)) for i in range(3)]


def mul_t(a, v):  # A^T v: body -> primary
    return [sum(a[j][i] * v[j] for j in range(3)) for i in range(3)]


def add(u, v, k=1.0):
    return [u[i] + k * v[i] for i in range(3)]


def dot(u, v):
    return sum(u[i] * v[i] for i in range(3))


def norm(u):
    return math.sqrt(dot(u, u))


def steer(p, v, q_chase, q_target, target_valid: bool):
    """The law of step 2: (durations[14], desired velocity, goal, range to the port) from what guidance knows."""
    if target_valid:
        a_t = dcm(q_target)
        axis = mul_t(a_t, [1.0, 0.0, 0.0])  # target +x (the docking axis) in the primary frame
        port = mul_t(a_t, list(TARGET_DOCKING_TIP))
    else:  # no attitude yet: assume the port faces us
        r = norm(p) or 1.0
        axis = [c / r for c in p]
        port = [TARGET_DOCKING_TIP[0] * c for c in axis]
    goal = add(port, axis, CHASE_DOCKING_TIP_X)  # centre of mass when the tips touch, chase aligned
    e = add(p, goal, -1.0)
    along = dot(e, axis)
    lateral = add(e, axis, -along)
    lat = norm(lateral)
    v_des = [0.0, 0.0, 0.0]
    if lat > 1e-6:
        v_des = add(v_des, lateral, -min(0.1 * lat, 0.3) / lat)
    if along < 0.0:  # behind the port plane: back out along the axis
        v_des = add(v_des, axis, 0.1)
    elif lat < max(0.3, 0.2 * along):  # close enough to the axis: close in
        v_des = add(v_des, axis, -min(0.04 + 0.03 * along, 0.5))
    dv_body = mul(dcm(q_chase), add(v_des, v, -1.0))
    durations = [0.0] * N_THRUSTERS
    for i, ((plus, f_plus), (minus, f_minus)) in PULSES.items():
        if abs(dv_body[i]) < DEADBAND_MPS:
            continue
        ids, force = (plus, f_plus) if dv_body[i] > 0 else (minus, f_minus)
        t = min(MASS_KG * abs(dv_body[i]) / (force * len(ids)), MAX_PULSE_S)
        for j in ids:
            durations[j] = t
    return durations, v_des, goal, norm(add(p, port, -1.0))


class MinimalGuidance(Node):
    def __init__(self, use_attitude: bool) -> None:
        super().__init__("guidance_node")
        self.required = {"meas", "pos"} | ({"att"} if use_attitude else set())
        self.pending: dict[int, dict] = {}
        self.next_cycle = 0
        self.outcome: str | None = None
        self.last_input = time.monotonic()
        self.pub_cmd = self.create_publisher(ThrusterCommand, COMMAND, QOS)
        self.pub_status = self.create_publisher(GuidanceStatus, STATUS, QOS)
        self.create_subscription(NavMeasurement, MEASUREMENT, lambda m: self.put("meas", m), QOS)
        self.create_subscription(PositionEstimate, POSITION, lambda m: self.put("pos", m), QOS)
        if use_attitude:
            self.create_subscription(AttitudeEstimate, ATTITUDE, lambda m: self.put("att", m), QOS)
        self.create_subscription(RunStatus, RUN_STATUS, self.on_run_status, QOS)

    def put(self, name: str, msg) -> None:
        """Step 1: keep the input under its cycle; answer every cycle whose inputs are complete, in order."""
        self.last_input = time.monotonic()
        if msg.cycle < self.next_cycle:
            return  # a repeat of a cycle already answered
        self.pending.setdefault(msg.cycle, {})[name] = msg
        while self.required <= self.pending.get(self.next_cycle, {}).keys():
            self.answer(self.next_cycle, self.pending.pop(self.next_cycle))
            self.next_cycle += 1

    def answer(self, cycle: int, inputs: dict) -> None:
        """Steps 2 and 3 for one cycle."""
        meas, pos, att = inputs["meas"], inputs["pos"], inputs.get("att")
        stamp_ns = meas.header.stamp.sec * 1_000_000_000 + meas.header.stamp.nanosec + COMMAND_AFTER_MEASUREMENT_NS
        p, v = [float(x) for x in pos.state[0:3]], [float(x) for x in pos.state[3:6]]  # (numpy arrays in a msg)
        p = add(p, v, COMMAND_AFTER_MEASUREMENT_NS * 1e-9)  # the estimate is at the epoch: carry it to the command
        q_c = (meas.imu.attitude.x, meas.imu.attitude.y, meas.imu.attitude.z, meas.imu.attitude.w)
        q_t = tuple(float(x) for x in att.state[0:4]) if att is not None else (0.0, 0.0, 0.0, 1.0)
        durations, v_des, goal, port_range = steer(p, v, q_c, q_t, att is not None and att.valid)
        cmd = ThrusterCommand(cycle=cycle, lens="short" if port_range < LENS_SWITCH_RANGE_M else "long",
                              mode="minimal")
        cmd.header.stamp.sec, cmd.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        cmd.header.frame_id = "chase"
        cmd.durations = [float(d) for d in durations]
        cmd.on = [bool(d > 0.0) for d in durations]
        self.pub_cmd.publish(cmd)
        status = GuidanceStatus(cycle=cycle, mode="minimal", range_estimate=float(port_range),
                                detail=json.dumps({"desired_velocity": v_des}))
        status.header = cmd.header
        status.goal.x, status.goal.y, status.goal.z = goal
        status.attitude_error = [0.0, 0.0, 0.0]
        self.pub_status.publish(status)
        if cycle % 20 == 0:
            self.get_logger().info(f"cycle {cycle}: {port_range:.1f} m from the port")

    def on_run_status(self, msg: RunStatus) -> None:
        if msg.state in ("finished", "aborted"):
            self.outcome = f"{msg.state}: {msg.outcome}" + (f" ({msg.detail})" if msg.detail else "")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--no-attitude", action="store_true", help="the scenario has no attitude filter (phase2)")
    ap.add_argument("--idle-timeout", type=float, default=60.0, help="give up after this long without input (s)")
    args = ap.parse_args(argv)
    rclpy.init()
    node = MinimalGuidance(use_attitude=not args.no_attitude)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while node.outcome is None and time.monotonic() - node.last_input < args.idle_timeout:
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):  # Ctrl-C
        pass
    finally:
        outcome = node.outcome
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    if outcome is None:
        print(f"minimal_guidance: no run to answer for {args.idle_timeout:g} s, stopping", file=sys.stderr)
        return 1
    print(f"minimal_guidance: run {outcome}, {node.next_cycle} cycles answered")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

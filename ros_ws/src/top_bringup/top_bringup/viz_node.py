"""viz: a Foxglove WebSocket server on this machine showing the robot live.

Open Foxglove, connect to ws://127.0.0.1:<port> (Foxglove WebSocket). Channels:
- ``/tf`` (foxglove.FrameTransforms): every link of the robot, world -> base -> ... -> link, from
  /joint_states and the base pose (/sim/ground_truth when published, else the /imu orientation
  with the feet on the floor, as on a real robot);
- ``/robot/scene`` (foxglove.SceneUpdate): the robot's visual meshes, frame-locked to the links,
  sent whenever a client subscribes;
- ``/reference/hands`` (foxglove.SceneUpdate): the palms of /top/target (the re-timed target) and
  of /reference/motion (the source), in the base frame;
- ``/plots/target``, ``/plots/stability``, ``/plots/base``, ``/plots/sim`` (JSON): applied dt, slow
  factor, lag; ZML distance; base tilt and height; fall flag and deadline misses;
- ``/operator/status`` (foxglove.Log): the teleop node's status as it changes (calibration
  progress and result, rate, staleness; a warning while the operator must stand neutral), and
  the current status again whenever a client subscribes, so a late client is not left blank.

Log times are the messages' stamps (sim time in a sim graph), and the server broadcasts the newest
one as its time, so Foxglove's timeline is the graph's clock. Transforms and hands go out at most
``rate`` times per wall-clock second; plot rows go out for every message. Conversions are
top_core.link_frames (kinematics) and top_bringup.foxglove_scene (messages).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import foxglove
import numpy as np
from foxglove.channels import FrameTransformsChannel, LogChannel, SceneUpdateChannel
from foxglove.websocket import ServerListener
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState

from top_bringup import foxglove_scene as fx
from top_core.errors import ConfigError
from top_core.link_frames import BaseSync, LinkFrames, RobotState
from top_core.robots import get_robot
from top_core.rotations import tilt_angle
from top_core.visual_model import visual_geoms
from top_msgs.msg import MotionFrame, MotionTarget, NodeStatus, SimStatus, StabilityState
from top_ros import qos
from top_ros.conversions import stamp_to_ns
from top_ros.node import TopNode, run
from top_ros.params import declare, param

# NOTE: loopback only, not a parameter: the stack keeps every socket on this machine (a test
# checks that no node listens outside loopback); reach it from elsewhere through an SSH tunnel.
HOST = "127.0.0.1"
# An observer never holds the graph back: a shallow reliable queue that drops the oldest sample.
VIEW = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)


@dataclass(frozen=True)
class VizParams:
    port: int = param(
        8765, "Foxglove WebSocket port on 127.0.0.1 (0: any free port, named in the node status)", 0, 65535
    )
    rate: float = param(30.0, "most transform and reference-hand updates sent per wall-clock second", 1.0, 500.0)
    scene: bool = param(True, "send the robot's visual meshes as a scene (about 20 MB per subscribing client)")
    ground_truth: bool = param(
        True, "base pose from /sim/ground_truth when it is published (false: from /imu, as on a real robot)"
    )
    max_base_age: float = param(0.5, "s of stamp difference after which a base pose source is stale", 0.01, 60.0)


class _SubscribeRequests(ServerListener):
    """Notes the topics that a client subscribed to and that are sent once per subscription (the
    scene, the operator status); the node sends them from its own thread."""

    TOPICS = (fx.SCENE_TOPIC, fx.OPERATOR_TOPIC)

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._pending: set[str] = set()

    def on_subscribe(self, client, channel) -> None:
        if channel.topic in self.TOPICS:
            with self._lock:
                self._pending.add(channel.topic)

    def take(self) -> set[str]:
        """The topics requested since the last call."""
        with self._lock:
            pending, self._pending = self._pending, set()
        return pending


class Viz(TopNode):
    def __init__(self, **kwargs):
        super().__init__("viz", **kwargs)
        p = self.params = declare(self, VizParams)
        self.robot = get_robot()
        self.frames = LinkFrames.for_robot(self.robot)
        self.sync = BaseSync(self.frames, max_age=p.max_base_age)
        self.geoms = visual_geoms(self.frames.rm.model) if p.scene else []
        self.fox = foxglove.Context()
        self.requests = _SubscribeRequests()
        try:
            self.server = foxglove.start_server(
                name="top viz",
                host=HOST,
                port=p.port,
                context=self.fox,
                server_listener=self.requests,
                capabilities=[foxglove.Capability.Time],
            )
        except Exception as e:  # noqa: BLE001 - the SDK raises its own error types
            raise ConfigError(
                f"cannot serve Foxglove on {HOST}:{p.port} ({e}); choose another port "
                "(parameter port, 0 for any free port)"
            ) from None
        self.port = self.server.port
        self.ch_tf = FrameTransformsChannel(fx.TF_TOPIC, context=self.fox)
        self.ch_scene = SceneUpdateChannel(fx.SCENE_TOPIC, context=self.fox)
        self.ch_hands = SceneUpdateChannel(fx.HANDS_TOPIC, context=self.fox)
        self.ch_plots = {t: foxglove.Channel(t, schema=fx.plot_schema(t), context=self.fox) for t in fx.PLOTS}
        self.ch_operator = LogChannel(fx.OPERATOR_TOPIC, context=self.fox)
        # (state, node name, stamp) of the newest status; its stamp is not the graph's clock (teleop
        # stamps wall time) and is used only while no robot message has set one
        self._operator: tuple[str, str, int] = ("", "", 0)
        self._operator_sent = True
        self.newest_ns = 0
        self._state: RobotState | None = None
        self._state_sent = True
        self._hands: dict[str, tuple[int, np.ndarray]] = {}
        self._hands_sent = True
        self.create_subscription(JointState, "/joint_states", self.on_joint_state, VIEW)
        self.create_subscription(Imu, "/imu", self.on_imu, VIEW)
        if p.ground_truth:
            self.create_subscription(Odometry, "/sim/ground_truth", self.on_ground_truth, VIEW)
        self.create_subscription(MotionTarget, "/top/target", self.on_target, VIEW)
        self.create_subscription(MotionFrame, "/reference/motion", self.on_reference, VIEW)
        self.create_subscription(StabilityState, "/sim/stability", self.on_stability, VIEW)
        self.create_subscription(SimStatus, "/sim/status", self.on_status, VIEW)
        self.create_subscription(NodeStatus, "/teleop/status", self.on_operator, qos.STATUS)
        # steady clock: a lockstep graph's sim time stands still until it starts
        self.create_timer(1.0 / p.rate, self.on_tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"Foxglove: connect to ws://{HOST}:{self.port}")
        self.set_state(f"serving Foxglove on ws://{HOST}:{self.port}", ready=True)

    # ------------------------------------------------------------ inputs
    def _stamp(self, header) -> int:
        ns = stamp_to_ns(header.stamp)
        # the newest stamp of all topics, which arrive a little out of order; a jump back of more
        # than a second is a restarted clock (a new sim), not a late message
        if ns > self.newest_ns or ns < self.newest_ns - 1_000_000_000:
            self.newest_ns = ns
        return ns

    def _take(self, states: list[RobotState]) -> None:
        for s in states:
            self._state, self._state_sent = s, False
            self._plot(
                "/plots/base",
                s.stamp_ns,
                tilt=tilt_angle(s.base.orientation),
                height=s.base.position[2],
                source=s.base.source,
            )

    def on_joint_state(self, msg: JointState) -> None:
        try:
            q = self.frames.joint_positions(msg.name, msg.position)
            self._take(self.sync.joint_state(self._stamp(msg.header), q))
        except Exception as e:  # noqa: BLE001 - reject, never kill the executor
            self.reject("/joint_states", type(e).__name__, str(e))
            return
        self.accept()

    def on_ground_truth(self, msg: Odometry) -> None:
        p, o = msg.pose.pose.position, msg.pose.pose.orientation
        try:
            self._take(self.sync.ground_truth(self._stamp(msg.header), (p.x, p.y, p.z), (o.w, o.x, o.y, o.z)))
        except Exception as e:  # noqa: BLE001
            self.reject("/sim/ground_truth", type(e).__name__, str(e))
            return
        self.accept()

    def on_imu(self, msg: Imu) -> None:
        o = msg.orientation
        try:
            self._take(self.sync.imu(self._stamp(msg.header), (o.w, o.x, o.y, o.z)))
        except Exception as e:  # noqa: BLE001
            self.reject("/imu", type(e).__name__, str(e))
            return
        self.accept()

    def _reference(self, topic: str, kind: str, msg) -> int | None:
        """Stamp of a valid reference message (its pose kept for the hand markers), else None."""
        try:
            q = self.frames.joint_positions(msg.joint_names, msg.position)
        except Exception as e:  # noqa: BLE001
            self.reject(topic, type(e).__name__, str(e))
            return None
        ns = self._stamp(msg.header)
        self._hands[kind] = (ns, q)
        self._hands_sent = False
        self.accept()
        return ns

    def on_target(self, msg: MotionTarget) -> None:
        ns = self._reference("/top/target", "target", msg)
        if ns is not None:
            self._plot(
                "/plots/target",
                ns,
                applied_dt=msg.applied_dt,
                slow_factor=msg.slow_factor,
                lag=msg.lag,
                playhead=msg.playhead,
                holding=msg.holding,
            )

    def _plot(self, channel: str, ns: int, **values) -> None:
        """One row of a plot channel, logged at the message's stamp."""
        self.ch_plots[channel].log(fx.plot_row(channel, ns, **values), log_time=ns)

    def on_reference(self, msg: MotionFrame) -> None:
        self._reference("/reference/motion", "source", msg)

    def on_stability(self, msg: StabilityState) -> None:
        ns = self._stamp(msg.header)
        self._plot(
            "/plots/stability",
            ns,
            zml_distance=msg.zml_distance if msg.zmp_valid else float("nan"),
            com_margin=msg.com_margin,
            zmp_inside=msg.zmp_inside,
        )
        self.accept()

    def on_status(self, msg: SimStatus) -> None:
        ns = self._stamp(msg.header)
        self._plot(
            "/plots/sim",
            ns,
            fallen=msg.fallen,
            deadline_misses=msg.deadline_misses,
            watchdog_state=msg.watchdog_state,
        )
        self.accept()

    def on_operator(self, msg: NodeStatus) -> None:
        if (msg.state, msg.node_name) != self._operator[:2]:  # re-published once a second: log changes only
            self._operator = (msg.state, msg.node_name, stamp_to_ns(msg.header.stamp))
            self._operator_sent = False
        self.accept()

    # ------------------------------------------------------------ outputs
    def on_tick(self) -> None:
        requested = self.requests.take()
        if fx.SCENE_TOPIC in requested and self.geoms:
            self.ch_scene.log(fx.robot_scene(self.geoms, self.newest_ns), log_time=self.newest_ns)
        # a change, or a new subscriber: at most one line a tick, so the two never double up
        if self._operator[0] and (not self._operator_sent or fx.OPERATOR_TOPIC in requested):
            self._operator_sent = True
            state, node, stamp = self._operator
            ns = self.newest_ns or stamp
            self.ch_operator.log(fx.operator_log(state, node, ns), log_time=ns)
        # nothing is computed for a channel nobody subscribes to; it goes out once someone does
        s = self._state
        if s is not None and not self._state_sent and self.ch_tf.has_sinks():
            self._state_sent = True
            self.ch_tf.log(fx.frame_transforms(self.frames.transforms(s.q, s.base), s.stamp_ns), log_time=s.stamp_ns)
        if self._hands and not self._hands_sent and self.ch_hands.has_sinks():
            self._hands_sent = True
            stamp = max(ns for ns, _ in self._hands.values())
            hands = {kind: self.frames.hand_positions(q) for kind, (_, q) in self._hands.items()}
            self.ch_hands.log(fx.hand_markers(hands, self.robot.base_body, stamp), log_time=stamp)
        if self.newest_ns:
            self.server.broadcast_time(self.newest_ns)

    def destroy_node(self):
        server, self.server = getattr(self, "server", None), None
        if server is not None:
            server.stop()
        return super().destroy_node()


def main(args=None) -> None:
    raise SystemExit(run(Viz, args))


if __name__ == "__main__":
    main()

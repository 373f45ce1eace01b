"""teleop: operator poses -> retargeted live MotionFrames on /reference/motion.

``source`` picks where poses come from:

- ``file:PATH``: a CSV or NPZ recording (top_teleop.recording), played at ``file_rate``;
- ``udp``: JSON datagrams on ``udp_host:udp_port`` (top_teleop.udp_bridge; 127.0.0.1 by default);
- ``keyboard``: jog the hand targets in this terminal (top_teleop.keyboard; needs a tty);
- ``topic``: subscribe /teleop/human_pose (another node publishes the operator).

For file/udp/keyboard the node also publishes the operator poses on /teleop/human_pose. Frames
go out at ``rate`` (100 Hz: the 0.01 s source interval the time optimizer assumes) on a steady
clock (``pace=steady``), or, for a file source only, on the simulator's /clock (``pace=clock``:
a scripted session against a lockstep sim, whose result then does not depend on whether this
machine keeps up with real time), ``live=true``, ``source_id`` = the session id, ``source_time = frame_index / rate``.
The NodeStatus state is a status line: rate, IK error, stale flag, rejections. Service
``~/calibrate`` (std_srvs/Trigger) re-calibrates from the next poses (operator in the neutral
pose). Calibration, retargeting and scheduling live in top_teleop.session (no rclpy here).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from rclpy.clock import Clock, ClockType
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from top_core.errors import ConfigError, InvalidInputError
from top_msgs.msg import HumanPose, MotionFrame, MotionTarget
from top_ros import qos
from top_ros.conversions import human_pose_fields, human_pose_msg, motion_frame_msg, stamp_to_seconds
from top_ros.node import TopNode, run
from top_ros.params import declare, param
from top_teleop.keypoints import KeypointError, Pose, make_pose
from top_teleop.retarget import RetargetConfig, Retargeter
from top_teleop.session import TeleopSession
from top_teleop.sources import LatestPose

SOURCES = ("file:PATH", "udp", "keyboard", "topic")
PACES = ("steady", "clock")
# NOTE: best effort matches both reliable and best-effort pose publishers (trackers often are the latter).
POSE_IN = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)


@dataclass(frozen=True)
class TeleopParams:
    source: str = param("udp", "pose source: file:PATH, udp, keyboard, or topic (subscribe /teleop/human_pose)")
    rate: float = param(100.0, "MotionFrame rate (Hz); the time optimizer assumes 100", 10.0, 500.0)
    session_id: str = param("", "source_id of the frames ('' = teleop/<source>/<start time>)")
    motion_topic: str = param("/reference/motion", "where the live MotionFrames go")
    pose_topic: str = param("/teleop/human_pose", "operator poses: published (file/udp/keyboard) or read (topic)")
    wait_for_subscribers: int = param(
        1, "start the session once this many subscribers match motion_topic (frame 0 must not be lost)", 0, 1000
    )
    stale_timeout: float = param(0.5, "s without a new pose after which a live source is stale (holds)", 0.01, 60.0)
    calibration_frames: int = param(10, "neutral-pose frames used for calibration", 1, 1000)
    max_burst: int = param(10, "most frames published per tick when ticks run late", 1, 1000)
    udp_host: str = param("127.0.0.1", "UDP bind address (0.0.0.0 exposes the bridge to the network)")
    udp_port: int = param(9870, "UDP port (0: any free port)", 0, 65535)
    udp_max_datagram: int = param(16384, "largest accepted datagram (bytes)", 64, 65507)
    udp_max_rate: float = param(200.0, "accepted datagrams per second", 1.0, 10000.0)
    udp_restart_gap: float = param(
        1.0,
        "a pose time this many s older than the last starts a new operator stream (a restarted sender): a new clip",
        0.0,
        1e6,
    )
    recalibrate_on_restart: bool = param(
        False, "recalibrate from the next poses when the operator's stream starts over"
    )
    ignore_unknown_keypoints: bool = param(False, "drop unknown keypoint names instead of rejecting the pose")
    file_rate: float = param(1.0, "file playback speed (recording s per s)", 0.01, 100.0)
    file_loop: bool = param(False, "loop the file (the wrap-around is smoothed by the filter, not blended)")
    exit_at_end: bool = param(
        False,
        "exit once the last file frame has been executed (/top/target reports the motion complete) or "
        "end_timeout after it was sent",
    )
    end_timeout: float = param(
        10.0, "exit_at_end: most s (of the session clock) to wait for the robot to finish the motion", 0.0, 600.0
    )
    keyboard_step: float = param(0.02, "keyboard jog step (m)", 0.005, 0.1)
    waist_gain: float = param(1.0, "robot waist yaw per rad of operator torso yaw", 0.0, 2.0)
    smoothing_time: float = param(0.03, "exponential smoothing of the joint targets (s, 0: off)", 0.0, 2.0)
    velocity_scale: float = param(0.5, "fraction of the joint velocity limits the stream may use", 0.01, 1.0)
    pace: str = param(
        "steady",
        "frame clock: steady (wall time) or clock (/clock of a lockstep sim; file sources only)",
        choices=PACES,
    )


def pose_to_msg(pose: Pose, stamp) -> HumanPose:
    return human_pose_msg(stamp, pose.names, pose.positions, pose.orientations, pose.confidence)


def msg_to_pose(msg: HumanPose, ignore_unknown: bool = False) -> Pose:
    """HumanPose -> validated Pose (KeypointError on bad input). Zero quaternions: unknown."""
    try:
        names, pos, ori, conf, t = human_pose_fields(msg)
    except InvalidInputError as e:
        raise KeypointError("schema", str(e)) from None
    return make_pose(names, pos, ori, conf, t, ignore_unknown=ignore_unknown)


class Teleop(TopNode):
    def __init__(self, **kwargs):
        super().__init__("teleop", **kwargs)
        p = self.params = declare(self, TeleopParams)
        self.kind, _, arg = p.source.partition(":")
        if self.kind not in ("file", "udp", "keyboard", "topic") or (self.kind == "file") != bool(arg):
            raise ConfigError(f"parameter source={p.source!r} is not one of {list(SOURCES)}")
        if p.pace == "clock" and self.kind != "file":
            raise ConfigError(
                f"parameter pace=clock needs a file source, got source={p.source!r}: a live "
                "operator moves in wall time (use pace=steady)"
            )
        self.keys = None
        self.bridge = None
        # NOTE: the retargeter first: it is the slow, fallible part, and a later failure would
        # leave a bound socket or a terminal in cbreak mode behind.
        self.retargeter = Retargeter(
            config=RetargetConfig(
                waist_gain=p.waist_gain, smoothing_time=p.smoothing_time, velocity_scale=p.velocity_scale
            )
        )
        if self.kind == "file":
            from top_teleop.recording import FilePlayer

            source = FilePlayer.open(arg, rate=p.file_rate, loop=p.file_loop)
            label = f"file {arg}"
        elif self.kind == "udp":
            from top_teleop.udp_bridge import UdpBridgeConfig, UdpPoseBridge

            source = self.bridge = UdpPoseBridge(
                UdpBridgeConfig(
                    host=p.udp_host,
                    port=p.udp_port,
                    max_datagram=p.udp_max_datagram,
                    max_rate=p.udp_max_rate,
                    stale_timeout=p.stale_timeout,
                    ignore_unknown=p.ignore_unknown_keypoints,
                    restart_gap=p.udp_restart_gap,
                )
            )
            host, port = self.bridge.address
            label = f"udp {host}:{port}"
            self.get_logger().info(f"listening for operator datagrams on udp {host}:{port}")
            if host not in ("127.0.0.1", "localhost"):
                self.get_logger().warning(f"UDP bridge listens on {host}:{port}: reachable from the network")
        elif self.kind == "keyboard":
            from top_teleop.keyboard import HELP, KeyboardJog, TerminalKeys

            self.keys = TerminalKeys()
            source = self.jog = KeyboardJog(step=p.keyboard_step)
            self.keys.__enter__()
            label = "keyboard"
            self.get_logger().info(f"keyboard teleop: {HELP}")
        else:
            source = self.latest = LatestPose(p.stale_timeout)
            label = f"topic {p.pose_topic}"
            self.create_subscription(HumanPose, p.pose_topic, self.on_pose, POSE_IN)
        self.joint_names = list(self.retargeter.joint_names)
        self.session = TeleopSession(
            source,
            self.retargeter,
            period=1.0 / p.rate,
            calibration_frames=p.calibration_frames,
            max_burst=p.max_burst,
            sampled=self.kind == "file",
            label=label,
            recalibrate_on_restart=p.recalibrate_on_restart,
        )
        if self.kind == "file" and not self.session.calibrated:
            # a recording is calibrated once, from its own poses: without a neutral stretch the
            # session could never send a frame, and the graph would wait for it forever
            raise InvalidInputError(
                f"teleop source {p.source}: {self.session.calibration_note}; a recording must hold "
                f"{p.calibration_frames} neutral poses in a row (arms hanging, still), best at its start"
            )
        self.session_id = p.session_id or f"teleop/{self.kind}/{int(time.time())}"
        self.pub = self.create_publisher(MotionFrame, p.motion_topic, qos.REFERENCE)
        self.pub_pose = (
            self.create_publisher(HumanPose, p.pose_topic, qos.CONTROL_OUT) if self.kind != "topic" else None
        )
        self.create_service(Trigger, "~/calibrate", self.on_calibrate)
        # The file's last frame is sent long before the robot, slowed by TOP and lagging behind,
        # has executed it: a session that records the robot ends when the time optimizer says so.
        self._executed = False
        self._ended_at: float | None = None
        if p.exit_at_end:
            self.create_subscription(MotionTarget, "/top/target", self.on_target, qos.CONTROL)
        self.done = False
        self.exit_code = 0
        self._started = p.wait_for_subscribers == 0
        self._clock_now = 0.0
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        # NOTE: steady timers: a sim-time timer would stall with a lockstep sim, and a live
        # operator lives in wall time anyway. pace=clock ticks on each /clock message instead
        # (the lockstep sim publishes one per control period; the session publishes the frames due).
        if p.pace == "clock":
            from rosgraph_msgs.msg import Clock as ClockMsg

            self.create_subscription(ClockMsg, "/clock", self.on_clock, qos.CLOCK)
        else:
            self.create_timer(1.0 / p.rate, self.on_tick, clock=steady)
        self._announced: tuple[str, str] | None = None  # the calibration state last told on the console
        self.create_timer(1.0, self.on_status, clock=steady)
        self.set_state(self.session.status(self._now()), ready=True)

    # ------------------------------------------------------------ inputs
    def on_pose(self, msg: HumanPose) -> None:
        try:
            pose = msg_to_pose(msg, self.params.ignore_unknown_keypoints)
        except KeypointError as e:
            self.reject(self.params.pose_topic, e.reason, str(e))
            return
        self.accept()
        self.latest.update(pose, time.monotonic())

    def on_calibrate(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.session.request_calibration()
        response.success = True
        response.message = (
            f"re-calibrating from the next {self.params.calibration_frames} poses: "
            "operator in the neutral pose (arms hanging)"
        )
        return response

    def on_target(self, msg: MotionTarget) -> None:
        if msg.source_id == self.session_id and msg.motion_complete:
            self._executed = True

    # ------------------------------------------------------------ ticks
    def on_clock(self, msg) -> None:
        self._clock_now = stamp_to_seconds(msg.clock)
        self.on_tick(self._clock_now)

    def _now(self) -> float:
        """The session clock: steady wall time, or the newest /clock (pace=clock)."""
        return self._clock_now if self.params.pace == "clock" else time.monotonic()

    def on_tick(self, now: float | None = None) -> None:
        if self.done:
            return
        if not self._started:
            if self.pub.get_subscription_count() < self.params.wait_for_subscribers:
                return
            self._started = True
        if self.keys is not None:
            for k in self.keys.read(0.0):
                if self.jog.handle(k) is not None:
                    self.get_logger().info(self.jog.status_line())
        now = self._now() if now is None else now
        out = self.session.tick(now)
        if self.bridge is not None:
            for reason, detail in self.bridge.take_errors():
                self.reject("udp", reason, detail)
            self.messages_in = self.bridge.accepted
        for reason, detail in out.errors:
            self.reject("teleop", reason, detail)
        stamp = self.get_clock().now().to_msg()
        if self.pub_pose is not None:
            for pose in out.poses:
                self.pub_pose.publish(pose_to_msg(pose, stamp))
        for f in out.frames:
            self.pub.publish(self._frame_msg(f, stamp))
        if self.session.ended:
            if self._ended_at is None:
                self._ended_at = now
                self.on_status()
            if self.params.exit_at_end and (self._executed or now - self._ended_at >= self.params.end_timeout):
                if not self._executed:
                    self.get_logger().warning(
                        f"exit_at_end: the motion was not reported complete within "
                        f"{self.params.end_timeout} s of the last frame"
                    )
                self.done = True

    def _frame_msg(self, f, stamp) -> MotionFrame:
        return motion_frame_msg(
            stamp,
            source_id=self.clip_id(f.clip),
            frame_index=f.index,
            source_time=f.source_time,
            live=True,
            last_frame=f.last,
            joint_names=self.joint_names,
            position=f.position,
            velocity=f.velocity,
        )

    def clip_id(self, clip: int) -> str:
        """source_id of the session's ``clip``-th operator stream (the session id, then id/1, id/2...)."""
        return self.session_id if clip == 0 else f"{self.session_id}/{clip}"

    def on_status(self) -> None:
        extra = ""
        if self.session.clip:
            extra += f" | stream restarted x{self.session.clip} (clip {self.clip_id(self.session.clip)})"
        if self.bridge is not None:
            rej = {k: v for k, v in self.bridge.rejected.items() if v}
            if rej:
                extra += f" | rejected {sum(rej.values())} ({', '.join(f'{k} {v}' for k, v in sorted(rej.items()))})"
        elif self.messages_rejected:
            extra += f" | rejected {self.messages_rejected}"
        self.set_state(self.session.status(self._now(), extra))
        self._announce_calibration()

    def _announce_calibration(self) -> None:
        """Tell the operator on the console what calibration needs and when it is done (the same
        text as /teleop/status, once per change)."""
        s = self.session
        state = ("calibrated", s.calibration_note) if s.calibrated else ("waiting", s.calibration_note)
        if state == self._announced:
            return
        self._announced = state
        if s.calibrated:
            self.get_logger().info(f"calibrated ({s.calibration_note}): the robot follows the operator")
        elif s.calibration_note:
            self.get_logger().warning(f"{s.calibration_note}; stand in the neutral pose (arms hanging, still)")
        else:
            self.get_logger().info(
                f"calibrating from the next {s.calibration_frames} poses: stand in the neutral "
                "pose (arms hanging beside the body, still)"
            )

    def destroy_node(self):
        if self.keys is not None:
            self.keys.restore()
        if self.bridge is not None:
            self.bridge.close()
        return super().destroy_node()


def main(args=None) -> None:
    raise SystemExit(run(Teleop, args))


if __name__ == "__main__":
    main()

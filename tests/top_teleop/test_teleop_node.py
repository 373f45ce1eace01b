"""teleop node in process (own rclpy Context, the test run's ROS_DOMAIN_ID): the file source
streams live MotionFrames and HumanPoses; the UDP source survives garbage and says so in its
status. Every wait is on a condition (matching, messages, states), never a fixed sleep."""

import contextlib
import json
import socket
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from top_core.errors import ConfigError
from top_core.robots import get_robot
from top_msgs.msg import HumanPose, MotionFrame, NodeStatus
from top_ros import qos
from top_teleop.sample_motion import fast_wave
from top_teleop.skeleton import OperatorSkeleton
from top_teleop.udp_bridge import send_pose

UPPER = list(get_robot().upper_joint_names)


def spin_until(ex, cond, timeout=30.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not cond():
        ex.spin_once(timeout_sec=0.02)
    return cond()


def wait_until(cond, timeout: float) -> bool:
    """Poll without spinning (discovery runs in the middleware's own threads)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not cond():
        time.sleep(0.01)
    return cond()


class Listener:
    def __init__(self, ctx):
        self.node = rclpy.create_node("teleop_test_listener", context=ctx)
        self.frames, self.poses, self.states = [], [], []
        self.node.create_subscription(MotionFrame, "/reference/motion", self.frames.append, qos.REFERENCE)
        self.node.create_subscription(HumanPose, "/teleop/human_pose", self.poses.append, qos.CONTROL)
        self.node.create_subscription(NodeStatus, "/teleop/status", lambda m: self.states.append(m.state), qos.STATUS)


@contextlib.contextmanager
def spinning(ctx, *nodes):
    """One executor over ``nodes``; shut down and every node destroyed afterwards."""
    ex = SingleThreadedExecutor(context=ctx)
    for n in nodes:
        ex.add_node(n)
    try:
        yield ex
    finally:
        ex.shutdown()
        for n in nodes:
            n.destroy_node()


def teleop(ctx, **params):
    from top_teleop.teleop_node import Teleop

    return Teleop(context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])


def test_file_source_streams_live_frames_to_the_end(ctx, tmp_path):
    path = tmp_path / "wave.npz"
    fast_wave(duration=1.0).save_npz(str(path))
    node = teleop(ctx, source=f"file:{path}", file_rate=2.0, wait_for_subscribers=1, session_id="op/7")
    listen = Listener(ctx)
    # the node waits for a subscriber of its frames, not of its poses: match the pose topic first
    assert wait_until(lambda: node.pub_pose.get_subscription_count() >= 1, 20.0), "pose topic never matched"
    with spinning(ctx, node, listen.node) as ex:
        assert spin_until(ex, lambda: any(f.last_frame for f in listen.frames)), len(listen.frames)
        assert spin_until(ex, lambda: any("end_of_file" in s for s in listen.states), 10.0), listen.states
        frames = listen.frames
        # 1 s of recording at 2x speed, 100 Hz: 51 frames (0.0, 0.02, ... 1.0 s of recording)
        assert [f.frame_index for f in frames] == list(range(len(frames))) and len(frames) == 51
        assert all(f.live and f.source_id == "op/7" and list(f.joint_names) == UPPER for f in frames)
        assert [f.source_time for f in frames[:3]] == pytest.approx([0.0, 0.01, 0.02])
        assert frames[-1].last_frame and not any(f.last_frame for f in frames[:-1])
        assert list(frames[0].base_orientation_6d) == [1, 0, 0, 0, 1, 0] and len(frames[0].position) == 15
        assert spin_until(ex, lambda: len(listen.poses) >= 51, 5.0), len(listen.poses)
        assert listen.poses[0].header.frame_id == "operator" and "left_wrist" in listen.poses[0].keypoint_names


def test_udp_source_rejects_garbage_keeps_streaming_and_reports_stale(ctx):
    node = teleop(ctx, source="udp", udp_port=0, stale_timeout=0.2, calibration_frames=3)
    listen = Listener(ctx)
    addr = node.bridge.address
    pose = OperatorSkeleton().neutral()
    with spinning(ctx, node, listen.node) as ex, socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        assert addr[0] == "127.0.0.1"
        sent, last = 0, -1.0

        def feed_until(cond):
            def step():
                nonlocal sent, last
                now = time.monotonic()
                if now - last >= 0.01:  # an operator app at <= 100 Hz (the bridge allows 200)
                    send_pose(pose.with_time(sent * 0.01), addr, sock)
                    sent, last = sent + 1, now
                return cond()

            return spin_until(ex, step)

        assert feed_until(lambda: len(listen.frames) >= 20)
        nan_pose = json.dumps({"names": list(pose.names), "positions": pose.positions.tolist()}).replace(
            "0.48", "NaN", 1
        )
        for bad in (b"{oops", b"x" * 20000, nan_pose.encode()):
            sock.sendto(bad, addr)
        assert spin_until(ex, lambda: node.messages_rejected >= 3)
        n = len(listen.frames)
        assert feed_until(lambda: len(listen.frames) >= n + 10)  # still streaming
        want = ("malformed_json 1", "oversized 1", "non_finite 1")
        assert spin_until(ex, lambda: any(all(w in s for w in want) for s in listen.states), 5.0), listen.states[-2:]
        assert node.bridge.accepted == sent
        # stop sending: the source goes stale and the frames hold
        assert spin_until(ex, lambda: any("stale: yes" in s for s in listen.states), 10.0), listen.states[-3:]
        idx = [f.frame_index for f in listen.frames]
        assert idx == list(range(len(idx)))


def test_clock_pacing_publishes_the_frames_due_at_each_clock_and_none_between(ctx, tmp_path):
    """pace=clock: frames follow /clock (a lockstep sim's time), not the wall clock."""
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock

    path = tmp_path / "wave.npz"
    fast_wave(duration=1.0).save_npz(str(path))
    node = teleop(ctx, source=f"file:{path}", pace="clock", wait_for_subscribers=1)
    listen = Listener(ctx)
    pub = listen.node.create_publisher(Clock, "/clock", qos.CLOCK)

    def clock(t):
        pub.publish(Clock(clock=Time(sec=int(t), nanosec=int(round((t % 1) * 1e9)))))

    with spinning(ctx, node, listen.node) as ex:
        assert spin_until(ex, lambda: pub.get_subscription_count() >= 1 and node.pub.get_subscription_count() >= 1)
        clock(0.0)  # the session starts on the first clock: frame 0
        assert spin_until(ex, lambda: len(listen.frames) >= 1)
        spin_until(ex, lambda: False, 0.3)  # wall time passes, sim time does not
        assert len(listen.frames) == 1
        clock(0.02)  # one 20 ms control period of sim time: frames 1 and 2 (0.01 and 0.02 s)
        assert spin_until(ex, lambda: len(listen.frames) >= 3)
        spin_until(ex, lambda: False, 0.2)
        assert [f.frame_index for f in listen.frames] == [0, 1, 2]
        assert [f.source_time for f in listen.frames] == pytest.approx([0.0, 0.01, 0.02])


def test_exit_at_end_waits_until_the_robot_has_executed_the_last_frame(ctx, tmp_path):
    from top_msgs.msg import MotionTarget

    path = tmp_path / "wave.npz"
    fast_wave(duration=0.3).save_npz(str(path))
    node = teleop(ctx, source=f"file:{path}", file_rate=3.0, exit_at_end=True, session_id="op/9")
    listen = Listener(ctx)
    pub = listen.node.create_publisher(MotionTarget, "/top/target", qos.CONTROL)
    with spinning(ctx, node, listen.node) as ex:
        assert spin_until(ex, lambda: any(f.last_frame for f in listen.frames))
        spin_until(ex, lambda: node.done, 0.5)
        assert not node.done  # every frame sent, none executed yet
        pub.publish(MotionTarget(source_id="another/clip", motion_complete=True))
        spin_until(ex, lambda: node.done, 0.5)
        assert not node.done  # someone else's clip does not end this session
        pub.publish(MotionTarget(source_id="op/9", motion_complete=True))
        assert spin_until(ex, lambda: node.done, 5.0)


def test_exit_at_end_gives_up_after_end_timeout(ctx, tmp_path):
    path = tmp_path / "wave.npz"
    fast_wave(duration=0.3).save_npz(str(path))
    node = teleop(ctx, source=f"file:{path}", file_rate=3.0, exit_at_end=True, end_timeout=0.3)
    listen = Listener(ctx)
    with spinning(ctx, node, listen.node) as ex:
        assert spin_until(ex, lambda: node.done, 20.0)  # nobody reports completion: ends 0.3 s after the last frame
        assert any(f.last_frame for f in listen.frames)


def test_clock_pacing_refuses_a_live_source(ctx):
    with pytest.raises(ConfigError, match="pace=clock needs a file source"):
        teleop(ctx, source="udp", udp_port=0, pace="clock")


def test_a_recording_without_a_neutral_stretch_is_refused_at_start_naming_the_file(ctx, tmp_path):
    from top_core.errors import InvalidInputError
    from top_teleop.recording import PoseRecording

    rec = fast_wave(duration=0.3)
    pos = rec.positions.copy()
    names = list(rec.names)
    pos[:, names.index("left_wrist")] = pos[:, names.index("left_elbow")] + [0.2, 0.0, 0.05]  # raised throughout
    path = tmp_path / "raised.npz"
    PoseRecording.create(rec.times, names, pos).save_npz(str(path))
    with pytest.raises(InvalidInputError, match=f"teleop source file:{path}: calibration failed: .*left forearm"):
        teleop(ctx, source=f"file:{path}")


def test_bad_source_parameter_names_the_options(ctx):
    with pytest.raises(ConfigError, match="file:PATH"):
        teleop(ctx, source="webcam")


def test_topic_source_retargets_published_poses_and_rejects_bad_ones(ctx):
    from top_teleop.teleop_node import pose_to_msg

    node = teleop(ctx, source="topic", calibration_frames=2)
    listen = Listener(ctx)
    pub_node = rclpy.create_node("teleop_test_operator", context=ctx)
    pub = pub_node.create_publisher(HumanPose, "/teleop/human_pose", qos.CONTROL)
    pose = OperatorSkeleton().neutral()
    with spinning(ctx, node, listen.node, pub_node) as ex:
        assert spin_until(ex, lambda: pub.get_subscription_count() >= 2)  # teleop + listener
        last = [-1.0]

        def publish_until(cond):
            def step():
                if time.monotonic() - last[0] >= 0.01:
                    pub.publish(pose_to_msg(pose, pub_node.get_clock().now().to_msg()))
                    last[0] = time.monotonic()
                return cond()

            return spin_until(ex, step)

        assert publish_until(lambda: len(listen.frames) >= 10)
        bad = pose_to_msg(pose, pub_node.get_clock().now().to_msg())
        bad.positions[3].x = float("nan")
        pub.publish(bad)
        assert spin_until(ex, lambda: node.messages_rejected >= 1)
        assert "non_finite" in node.last_rejection or "NaN" in node.last_rejection
        n = len(listen.frames)
        assert publish_until(lambda: len(listen.frames) >= n + 5)
        assert listen.frames[0].frame_index == 0 and all(f.live for f in listen.frames)


def test_the_console_tells_the_operator_to_stand_neutral_and_when_calibration_is_done(ctx):
    node = teleop(ctx, source="udp", udp_port=0, calibration_frames=3)
    said = []

    class Console:
        def info(self, msg):
            said.append(("info", msg))

        def warning(self, msg):
            said.append(("warning", msg))

    node.get_logger = lambda: Console()
    try:
        node._announce_calibration()
        node._announce_calibration()  # once per change, not once per status tick
        assert said == [
            (
                "info",
                "calibrating from the next 3 poses: stand in the neutral pose (arms hanging beside the body, still)",
            )
        ]
        neutral = OperatorSkeleton().neutral()
        names = list(neutral.names)
        pos = neutral.positions.copy()
        pos[names.index("left_wrist")] += [0.3, 0.0, 0.25]  # the left forearm raised
        from top_teleop.keypoints import make_pose

        assert not node.session._calibrate([make_pose(names, pos)] * 3)
        node._announce_calibration()
        assert said[-1][0] == "warning" and "calibration failed" in said[-1][1] and "left" in said[-1][1]
        assert node.session._calibrate([neutral] * 3)
        node._announce_calibration()
        assert (
            said[-1][0] == "info" and said[-1][1].startswith("calibrated (") and "follows the operator" in said[-1][1]
        )
    finally:
        node.destroy_node()

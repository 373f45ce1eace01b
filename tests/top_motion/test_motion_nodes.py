"""bag_player and bag_recorder, in process (rclpy contexts of their own, test's ROS_DOMAIN_ID).

Every wait is on a condition (messages counted, subscriptions matched, a state reached) with a
generous timeout, never a fixed sleep.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import rclpy
from motion_helpers import UPPER, sine_clip, small_bag
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from top_core.errors import BagError, ConfigError
from top_motion.bag import MotionBag, load_clips, write_clips
from top_msgs.msg import MotionFrame, NodeStatus
from top_ros import qos


def spin_until(executor, cond, timeout=20.0, check=None) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        executor.spin_once(timeout_sec=0.02)
        if check is not None:
            check()
    return cond()


class Listener:
    """Frames, clip infos and player states, as received."""

    def __init__(self, ctx, topic="/reference/motion"):
        self.node = rclpy.create_node("test_listener", context=ctx)
        self.frames: list[MotionFrame] = []
        self.infos: list[str] = []
        self.states: list[str] = []
        self.node.create_subscription(MotionFrame, topic, self.frames.append, qos.REFERENCE)
        self.node.create_subscription(
            String, "/reference/clip_info", lambda m: self.infos.append(m.data), qos.REFERENCE
        )
        self.node.create_subscription(
            NodeStatus, "/bag_player/status", lambda m: self.states.append(m.state), qos.STATUS
        )


def player(ctx, bag, **params):
    from top_motion.bag_player_node import BagPlayer

    overrides = [Parameter("bag", value=str(bag))] + [Parameter(k, value=v) for k, v in params.items()]
    return BagPlayer(context=ctx, parameter_overrides=overrides)


def test_player_publishes_every_frame_in_order_and_signals_end_of_bag(ctx, tmp_path):
    bag = small_bag(tmp_path / "bag", lengths=(120, 80))
    node = player(ctx, bag, rate=20.0, lead_time=0.2)
    listen = Listener(ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(listen.node)
    assert spin_until(ex, lambda: "end_of_bag" in listen.states and len(listen.frames) >= 200)
    got = [(f.source_id, f.frame_index, f.last_frame) for f in listen.frames]
    expected = [("X/test/00", i, i == 119) for i in range(120)] + [("X/test/01", i, i == 79) for i in range(80)]
    assert got == expected
    assert list(listen.frames[0].joint_names) == list(UPPER)
    assert listen.frames[5].source_time == pytest.approx(0.05)
    assert len(listen.infos) == 2 and '"source_id": "X/test/01"' in listen.infos[1]
    assert node.state == "end_of_bag" and node.playback.published == 200
    ex.shutdown()
    node.destroy_node()
    listen.node.destroy_node()


def test_player_in_a_lockstep_graph_stays_lead_time_ahead_of_sim_time(ctx, tmp_path):
    """The test plays the sim: it publishes /clock and checks what has arrived at each step."""
    bag = small_bag(tmp_path / "bag", lengths=(150,))
    lead = 0.3
    node = player(ctx, bag, lead_time=lead, use_sim_time=True)
    listen = Listener(ctx)
    sim = rclpy.create_node("test_sim", context=ctx)
    clock_pub = sim.create_publisher(Clock, "/clock", qos.CLOCK)
    ex = SingleThreadedExecutor(context=ctx)
    for n in (node, listen.node, sim):
        ex.add_node(n)
    assert spin_until(ex, lambda: clock_pub.get_subscription_count() >= 1)

    def allowed(t):  # frames due at most `lead` s after sim time t
        return min(150, int(np.floor((t + lead) / 0.01 + 1e-6)) + 1)

    now = [0.0]

    def never_ahead():
        assert len(listen.frames) <= allowed(now[0]), f"{len(listen.frames)} frames at sim time {now[0]}"

    for k in range(0, 21):
        now[0] = 0.1 * k
        sec, ns = divmod(round(now[0] * 1e9), 1_000_000_000)
        clock_pub.publish(Clock(clock=rclpy.time.Time(seconds=sec, nanoseconds=ns).to_msg()))
        assert spin_until(ex, lambda: len(listen.frames) == allowed(now[0]), check=never_ahead), (
            f"{len(listen.frames)} frames at sim time {now[0]}, expected {allowed(now[0])}"
        )
    assert spin_until(ex, lambda: "end_of_bag" in listen.states)
    assert [f.frame_index for f in listen.frames] == list(range(150))
    ex.shutdown()
    for n in (node, listen.node, sim):
        n.destroy_node()


def test_player_refuses_bad_bags_and_parameters(ctx, tmp_path):
    with pytest.raises(BagError, match="does not exist"):
        player(ctx, tmp_path / "missing")
    bag = small_bag(tmp_path / "bag")
    with pytest.raises(BagError, match="topic missing"):
        player(ctx, bag, bag_topic="/reference/nothing")
    with pytest.raises(ConfigError, match="past the end"):
        player(ctx, bag, start_offset=100.0)


def test_player_executable_exits_with_a_clear_error(tmp_path):
    exe = os.path.join(os.path.dirname(sys.executable), "bag_player")
    r = subprocess.run(
        [exe, "--ros-args", "-p", f"bag:={tmp_path / 'nope'}"],
        capture_output=True,
        text=True,
        timeout=60,
        env=dict(os.environ),  # conftest.py set this run's ROS_DOMAIN_ID
    )
    assert r.returncode == 2
    assert "does not exist" in r.stderr and "nope" in r.stderr


def recorder(ctx, out, topics, **params):
    from top_motion.bag_recorder_node import BagRecorder

    overrides = [Parameter("topics", value=list(topics)), Parameter("output", value=str(out))]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    return BagRecorder(context=ctx, parameter_overrides=overrides)


def test_recorder_writes_exactly_what_was_published_under_load(ctx, tmp_path):
    n_frames, n_text = 3000, 1000
    src = rclpy.create_node("test_source", context=ctx)
    pub = src.create_publisher(MotionFrame, "/reference/motion", qos.REFERENCE)
    keep_all = QoSProfile(depth=10, history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
    pub_text = src.create_publisher(String, "/test/text", keep_all)
    rec = recorder(ctx, tmp_path / "rec", ["/reference/motion", "/test/text"])
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(rec)
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.02)

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    try:
        deadline = time.monotonic() + 20
        while (
            pub.get_subscription_count() < 1 or pub_text.get_subscription_count() < 1
        ) and time.monotonic() < deadline:
            time.sleep(0.005)  # polling a condition, not a fixed wait
        assert pub.get_subscription_count() >= 1 and pub_text.get_subscription_count() >= 1

        def text_burst():
            for i in range(n_text):
                pub_text.publish(String(data=f"message {i}"))

        other = threading.Thread(target=text_burst)  # a second publisher at the same time: load
        other.start()
        c = sine_clip("X/test/00", 50)
        for i in range(n_frames):
            m = MotionFrame()
            m.source_id = "X/load/00"
            m.frame_index = i
            m.source_time = i * 0.01
            m.last_frame = i == n_frames - 1
            m.joint_names = list(UPPER)
            m.position = c.positions[i % 50].tolist()
            m.velocity = c.velocities[i % 50].tolist()
            pub.publish(m)
        other.join()
        deadline = time.monotonic() + 30
        while sum(rec.written.values()) < n_frames + n_text and time.monotonic() < deadline:
            time.sleep(0.01)
    finally:
        stop.set()
        spinner.join()
    assert rec.counts() == {
        "/reference/motion": {"received": n_frames, "written": n_frames, "failed": 0},
        "/test/text": {"received": n_text, "written": n_text, "failed": 0},
    }
    path = rec.finish()
    assert path == tmp_path / "rec" and not any(p.name.startswith(".") for p in tmp_path.iterdir())
    assert rec.state.startswith("closed: received 4000, written 4000, lost 0")
    with MotionBag(path) as bag:
        idx = [f.frame_index for f in bag.frames()]
    assert idx == list(range(n_frames))
    (clip,) = load_clips(path)  # a recorded stream loads like a dataset (no clip_info: metadata computed)
    assert clip.frames == n_frames and np.array_equal(clip.positions[:50], c.positions)
    from rosbags.rosbag2 import Reader

    with Reader(path) as r:
        texts = [r for r in r.messages(connections=[x for x in r.connections if x.topic == "/test/text"])]
    assert len(texts) == n_text
    ex.shutdown()
    rec.destroy_node()
    src.destroy_node()


def test_player_to_recorder_round_trip(ctx, tmp_path):
    clips = [sine_clip("X/wave/00", 90), sine_clip("X/wave/01", 60, amplitude=0.4)]
    write_clips(tmp_path / "src", clips)
    rec = recorder(ctx, tmp_path / "rec", ["/reference/motion"], types="top_msgs/msg/MotionFrame", max_messages=150)
    play = player(ctx, tmp_path / "src", rate=20.0)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(rec)
    ex.add_node(play)
    assert spin_until(ex, lambda: rec.done)
    back = load_clips(tmp_path / "rec")
    assert [c.source_id for c in back] == ["X/wave/00", "X/wave/01"]
    for a, b in zip(clips, back, strict=True):
        assert np.array_equal(a.positions, b.positions) and np.array_equal(a.velocities, b.velocities)
    ex.shutdown()
    rec.destroy_node()
    play.destroy_node()


def test_recorder_parameters_are_checked(ctx, tmp_path):
    with pytest.raises(ConfigError, match="2 topics"):
        recorder(ctx, tmp_path / "r1", ["/a", "/b"], types="std_msgs/msg/String")
    with pytest.raises(ConfigError, match="duplicates"):
        recorder(ctx, tmp_path / "r2", ["/a", "/a"])
    small_bag(tmp_path / "exists")
    with pytest.raises(BagError, match="already exists"):
        recorder(ctx, tmp_path / "exists", ["/a"])


class RecorderProcess:
    """A separate bag_recorder process recording /reference/motion to ``out``, and a source
    node in the test's context publishing to it, matched (``stop`` ends both; its log)."""

    def __init__(self, ctx, out):
        exe = os.path.join(os.path.dirname(sys.executable), "bag_recorder")
        self.proc = subprocess.Popen(
            [exe, "--ros-args", "-p", "topics:=[/reference/motion]", "-p", f"output:={out}"],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
            env=dict(os.environ),  # conftest.py set this run's ROS_DOMAIN_ID
        )
        self.src = rclpy.create_node("test_source", context=ctx)
        self.pub = self.src.create_publisher(MotionFrame, "/reference/motion", qos.REFERENCE)
        self.states: list[str] = []
        self.src.create_subscription(
            NodeStatus, "/bag_recorder/status", lambda m: self.states.append(m.state), qos.STATUS
        )
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.src)
        assert spin_until(self.ex, lambda: self.pub.get_subscription_count() >= 1, timeout=30), "never subscribed"

    def publish_clip(self, c) -> None:
        n = len(c.positions)
        for i in range(n):
            self.pub.publish(
                MotionFrame(
                    source_id=c.source_id,
                    frame_index=i,
                    source_time=i * 0.01,
                    last_frame=i == n - 1,
                    joint_names=list(UPPER),
                    position=c.positions[i].tolist(),
                    velocity=c.velocities[i].tolist(),
                )
            )

    def wait_for_state(self, pred) -> None:
        assert spin_until(self.ex, lambda: any(pred(s) for s in self.states), timeout=30), self.states[-3:]

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.ex.shutdown()
        self.src.destroy_node()


@pytest.mark.graph
def test_recorder_process_closes_its_bag_on_ctrl_c(ctx, tmp_path):
    """A separate bag_recorder process: SIGINT after N messages leaves a complete bag of N."""
    import signal

    n = 500
    out = tmp_path / "rec"
    rec = RecorderProcess(ctx, out)
    try:
        c = sine_clip("X/test/00", n)
        rec.publish_clip(c)
        rec.wait_for_state(lambda s: f"written {n}," in s)
        rec.proc.send_signal(signal.SIGINT)
        log, _ = rec.proc.communicate(timeout=30)
    finally:
        rec.close()
    assert rec.proc.returncode == 0, log
    assert f"received {n}, written {n}, lost 0" in log
    (clip,) = load_clips(out)
    assert np.array_equal(clip.positions, c.positions)
    assert [p.name for p in tmp_path.iterdir()] == ["rec"]  # no partial folder left


@pytest.mark.graph
def test_a_recorder_stopped_while_behind_records_what_was_sent_before_the_stop(ctx, tmp_path):
    """A bag_recorder process frozen (SIGSTOP: a reader starved of CPU) while N messages are
    published, then woken and stopped in the same instant (SIGCONT, SIGINT: a graph ending while
    its recorder lags) still writes all N: it drains what was sent before it closes the bag."""
    import signal

    n = 300
    out = tmp_path / "rec"
    rec = RecorderProcess(ctx, out)
    try:
        rec.wait_for_state(lambda s: s.startswith("recording"))
        rec.proc.send_signal(signal.SIGSTOP)
        c = sine_clip("X/test/00", n)
        rec.publish_clip(c)
        rec.proc.send_signal(signal.SIGCONT)
        rec.proc.send_signal(signal.SIGINT)
        log, _ = rec.proc.communicate(timeout=30)
    finally:
        rec.close()
    assert rec.proc.returncode == 0, log
    assert f"received {n}, written {n}, lost 0" in log, log[-2000:]
    (clip,) = load_clips(out)
    assert np.array_equal(clip.positions, c.positions)


def test_recorder_on_sim_time_discovers_a_publisher_that_appears_while_the_clock_stands(ctx, tmp_path):
    """The start-up hang: in a lockstep graph sim time stands at 0 until every node has
    answered, and the bag player waits for the recorder's subscription. A recorder whose
    discovery ran on sim time never subscribed to a publisher that appeared after its start."""
    rec = recorder(ctx, tmp_path / "rec", ["/reference/motion"], use_sim_time=True)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(rec)
    clock_src = rclpy.create_node("test_clock", context=ctx)
    clock_pub = clock_src.create_publisher(Clock, "/clock", qos.CLOCK)
    clock_pub.publish(Clock())  # sim time 0, and it never moves
    ex.add_node(clock_src)
    spin_until(ex, lambda: False, timeout=0.5)  # the recorder's first discovery finds nothing
    assert "/reference/motion" not in rec.subscriptions_by_topic
    play = player(ctx, small_bag(tmp_path / "src"), use_sim_time=True, wait_for_subscribers=1)
    ex.add_node(play)
    assert spin_until(ex, lambda: "/reference/motion" in rec.subscriptions_by_topic, timeout=15.0), rec.state
    assert spin_until(ex, lambda: play.state == "playing", timeout=15.0)  # and the player starts on it
    ex.shutdown()
    for n in (play, clock_src, rec):
        n.destroy_node()


def test_player_gives_up_naming_the_topic_when_its_subscribers_never_match(ctx, tmp_path):
    play = player(ctx, small_bag(tmp_path / "src"), wait_for_subscribers=2, wait_timeout=1.0)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(play)
    t0 = time.monotonic()
    assert spin_until(ex, lambda: play.done, timeout=10.0)
    assert time.monotonic() - t0 < 5.0 and play.exit_code == 1 and not play.ready
    assert "/reference/motion has 0 of the 2 subscribers" in play.state
    ex.shutdown()
    play.destroy_node()


def test_an_out_of_range_or_mistyped_parameter_is_one_clear_line(tmp_path):
    exe = os.path.join(os.path.dirname(sys.executable), "bag_player")
    for value, words in (("-5.0", "out of range"), ("fast", "expecting type 'DOUBLE'")):
        r = subprocess.run(
            [exe, "--ros-args", "-p", f"rate:={value}", "-p", f"bag:={tmp_path}"],
            capture_output=True,
            text=True,
            timeout=60,
            env=dict(os.environ),  # conftest.py set this run's ROS_DOMAIN_ID
        )
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
        assert len(lines) == 1 and words in lines[0] and "rate" in lines[0], r.stderr

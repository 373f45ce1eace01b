"""The viz node as a process: a Foxglove WebSocket client connects, subscribes to every advertised
channel and checks the stream (link transforms against MuJoCo, the robot scene, the reference
hands, the plots) for robot-state messages that a probe publishes."""

import ipaddress
import re

import mujoco
import numpy as np
import psutil
import pytest
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu, JointState

from tests.graph.foxglove_client import FoxgloveClient
from tests.graph.helpers import Probe, graph, running
from top_bringup import foxglove_scene as fx
from top_core.model import RobotModel
from top_core.robots import get_robot
from top_core.rotations import quat_wxyz_to_matrix, tilt_angle
from top_msgs.msg import MotionFrame, MotionTarget, NodeStatus, SimStatus, StabilityState
from top_ros import qos
from top_ros.conversions import ns_to_stamp

pytestmark = pytest.mark.graph
ROBOT = get_robot()
URL = re.compile(r"ws://127\.0\.0\.1:(\d+)")
CHANNELS = (
    "/tf",
    "/robot/scene",
    "/reference/hands",
    "/plots/target",
    "/plots/stability",
    "/plots/base",
    "/plots/sim",
    "/operator/status",
)
OPERATOR = "udp: calibrating (3/10 poses): operator in the neutral pose, arms hanging"
BASE_POS = np.array([0.4, -0.3, 0.76])
BASE_QUAT = np.array([np.cos(0.35), 0.05, 0.0, np.sin(0.35)]) / np.linalg.norm([np.cos(0.35), 0.05, 0.0, np.sin(0.35)])
RNG = np.random.default_rng(3)
Q = RNG.uniform(ROBOT.lower_limits * 0.4, ROBOT.upper_limits * 0.4)
Q_TARGET = RNG.uniform(ROBOT.lower_limits * 0.4, ROBOT.upper_limits * 0.4)[ROBOT.upper_indices]
Q_SOURCE = RNG.uniform(ROBOT.lower_limits * 0.4, ROBOT.upper_limits * 0.4)[ROBOT.upper_indices]


def _kinematics(rm, q, pos, quat):
    data = mujoco.MjData(rm.model)
    data.qpos[:] = rm.model.qpos0
    data.qpos[0:3], data.qpos[3:7], data.qpos[rm.qpos_idx] = pos, quat, q
    mujoco.mj_kinematics(rm.model, data)
    return data


def _hands(rm, upper_q):
    q = ROBOT.default_positions.copy()
    q[ROBOT.upper_indices] = upper_q
    return _kinematics(rm, q, np.zeros(3), (1.0, 0.0, 0.0, 0.0)).site_xpos[rm.hand_sites]


def _world(tf):
    """{frame: (R, p)} composed from one FrameTransforms message."""
    world = {"world": (np.eye(3), np.zeros(3))}
    for t in tf.transforms:
        r, p = world[t.parent_frame_id]
        q = t.rotation
        world[t.child_frame_id] = (
            r @ quat_wxyz_to_matrix(np.array([q.w, q.x, q.y, q.z])),
            p + r @ np.array([t.translation.x, t.translation.y, t.translation.z]),
        )
    return world


class Source:
    """The probe's publishers of everything a robot graph publishes that viz reads."""

    def __init__(self, probe):
        n = probe.node
        self.pubs = {
            "/joint_states": n.create_publisher(JointState, "/joint_states", qos.CONTROL),
            "/imu": n.create_publisher(Imu, "/imu", qos.CONTROL),
            "/sim/ground_truth": n.create_publisher(Odometry, "/sim/ground_truth", qos.CONTROL),
            "/top/target": n.create_publisher(MotionTarget, "/top/target", qos.CONTROL),
            "/reference/motion": n.create_publisher(MotionFrame, "/reference/motion", qos.REFERENCE),
            "/sim/stability": n.create_publisher(StabilityState, "/sim/stability", qos.CONTROL),
            "/sim/status": n.create_publisher(SimStatus, "/sim/status", qos.CONTROL),
            "/teleop/status": n.create_publisher(NodeStatus, "/teleop/status", qos.STATUS),
        }

    def matched(self) -> bool:
        return all(p.get_subscription_count() >= 1 for p in self.pubs.values())

    def tick(self, ns: int, zmp_valid: bool) -> None:
        """One control tick in the simulator's order: state, IMU, base pose, then the rest."""
        stamp = ns_to_stamp(ns)
        js = JointState(name=list(ROBOT.joint_names), position=Q.tolist())
        js.header.stamp = stamp
        self.pubs["/joint_states"].publish(js)
        imu = Imu()
        imu.header.stamp = stamp
        imu.orientation.w, imu.orientation.x, imu.orientation.y, imu.orientation.z = map(float, BASE_QUAT)
        self.pubs["/imu"].publish(imu)
        gt = Odometry()
        gt.header.stamp, gt.header.frame_id, gt.child_frame_id = stamp, "world", ROBOT.base_body
        p, o = gt.pose.pose.position, gt.pose.pose.orientation
        p.x, p.y, p.z = map(float, BASE_POS)
        o.w, o.x, o.y, o.z = map(float, BASE_QUAT)
        self.pubs["/sim/ground_truth"].publish(gt)
        target = MotionTarget(
            joint_names=list(ROBOT.upper_joint_names),
            position=Q_TARGET.tolist(),
            applied_dt=0.03,
            slow_factor=3.0,
            lag=0.25,
            playhead=1.2,
        )
        target.header.stamp = stamp
        self.pubs["/top/target"].publish(target)
        frame = MotionFrame(
            joint_names=list(ROBOT.upper_joint_names), position=Q_SOURCE.tolist(), velocity=[0.0] * len(Q_SOURCE)
        )
        frame.header.stamp = stamp
        self.pubs["/reference/motion"].publish(frame)
        stab = StabilityState(
            zmp_valid=zmp_valid, zml_distance=0.05 if zmp_valid else float("nan"), com_margin=0.04, zmp_inside=zmp_valid
        )
        stab.header.stamp = stamp
        self.pubs["/sim/stability"].publish(stab)
        status = SimStatus(deadline_misses=3)
        status.header.stamp = stamp
        self.pubs["/sim/status"].publish(status)
        operator = NodeStatus(node_name="teleop", state=OPERATOR)
        operator.header.stamp = stamp
        self.pubs["/teleop/status"].publish(operator)


def base_from_ground_truth(tf) -> bool:
    t = tf.transforms[0].translation
    return np.allclose([t.x, t.y, t.z], BASE_POS)


def _last(client, topic, predicate=lambda m: True):
    return next((m for m in reversed(client.messages.get(topic, [])) if predicate(m)), None)


def test_viz_streams_links_scene_reference_hands_and_plots():
    rm = RobotModel.build(ROBOT)
    states: list[str] = []
    with Probe("viz_probe") as probe:
        with probe.lock:
            probe.node.create_subscription(NodeStatus, "/viz/status", lambda m: states.append(m.state), qos.STATUS)
            source = Source(probe)
        with running(graph({"name": "viz", "executable": "viz", "parameters": {"port": 0, "rate": 50.0}})) as launcher:
            probe.wait(lambda: any(URL.search(s) for s in states), what="the viz server's address in its status")
            port = int(next(URL.search(s) for s in states if URL.search(s)).group(1))
            conns = psutil.Process(launcher.procs["viz"].popen.pid).net_connections(kind="inet")
            with FoxgloveClient(f"ws://127.0.0.1:{port}") as client:
                client.wait(lambda: set(CHANNELS) <= set(client.channels), 30, "the advertised channels")
                client.subscribe(CHANNELS)
                probe.wait(source.matched, what="viz's subscriptions to every topic")

                def stability(valid):
                    return _last(client, "/plots/stability", lambda r: (r["zml_distance"] is not None) == valid)

                # once viz has seen a base pose, every joint state waits for the base pose of its stamp
                for k in range(200):
                    source.tick(1_000_000_000 + k * 20_000_000, zmp_valid=k % 2 == 1)
                    client.pump(0.05)
                    if (
                        _last(client, "/tf", base_from_ground_truth) is not None
                        and stability(True)
                        and stability(False)
                        and all(t in client.messages for t in CHANNELS)
                    ):
                        break
                else:
                    missing = [t for t in CHANNELS if t not in client.messages]
                    raise AssertionError(f"after 200 ticks nothing arrived on {missing}")
                client.wait(
                    lambda: _last(client, "/reference/hands", lambda m: len(m.entities) == 2) is not None,
                    10,
                    "both reference hands",
                )
                first_logs = list(client.messages["/operator/status"])
                # a client that subscribes later gets the current operator status, though it has not changed
                with FoxgloveClient(f"ws://127.0.0.1:{port}") as late:
                    late.wait(lambda: fx.OPERATOR_TOPIC in late.channels, 30, "the operator channel")
                    late.subscribe([fx.OPERATOR_TOPIC])
                    for k in range(200, 400):
                        source.tick(1_000_000_000 + k * 20_000_000, zmp_valid=True)
                        late.pump(0.05)
                        if fx.OPERATOR_TOPIC in late.messages:
                            break
                    late.pump(0.2)  # one tick more of the viz timer: a second line would show here

    # the links: every body, world -> base from the ground truth, each pose as MuJoCo computes it
    tf = _last(client, "/tf", base_from_ground_truth)
    assert tf is not None, f"no /tf after the base pose arrived; got {len(client.messages.get('/tf', []))}"
    data = _kinematics(rm, Q, BASE_POS, BASE_QUAT)
    world = _world(tf)
    assert len(tf.transforms) == rm.model.nbody - 1
    for b in range(1, rm.model.nbody):
        r, p = world[rm.model.body(b).name]
        np.testing.assert_allclose(p, data.xpos[b], atol=1e-6)
        np.testing.assert_allclose(r, data.xmat[b].reshape(3, 3), atol=1e-6)

    # the robot: one frame-locked entity per link, meshes as STL
    scene = client.messages["/robot/scene"][-1]
    assert sorted(e.frame_id for e in scene.entities) == sorted(rm.model.body(b).name for b in range(1, rm.model.nbody))
    assert all(e.frame_locked and e.models and e.models[0].media_type == "model/stl" for e in scene.entities)

    # the reference hands in the base frame: re-timed target and source
    hands = {e.id: e for e in _last(client, "/reference/hands", lambda m: len(m.entities) == 2).entities}
    for kind, upper_q in (("target", Q_TARGET), ("source", Q_SOURCE)):
        e = hands[f"reference_hands/{kind}"]
        assert e.frame_id == ROBOT.base_body and e.frame_locked
        got = [(s.pose.position.x, s.pose.position.y, s.pose.position.z) for s in e.spheres]
        np.testing.assert_allclose(got, _hands(rm, upper_q), atol=1e-6)

    # the plots, stamped with the messages' stamps
    target = client.messages["/plots/target"][-1]
    assert (target["applied_dt"], target["slow_factor"], target["lag"], target["holding"]) == (0.03, 3.0, 0.25, False)
    assert client.log_times["/plots/target"][-1] == target["timestamp"]["sec"] * 10**9 + target["timestamp"]["nsec"]
    assert _last(client, "/plots/stability", lambda r: r["zml_distance"] is not None)["zml_distance"] == 0.05
    assert _last(client, "/plots/stability", lambda r: r["zml_distance"] is None)["zmp_inside"] is False  # NaN: null
    base = _last(client, "/plots/base", lambda r: r["source"] == "ground_truth")
    assert base["tilt"] == pytest.approx(tilt_angle(BASE_QUAT)) and base["height"] == pytest.approx(BASE_POS[2])
    sim = client.messages["/plots/sim"][-1]
    assert (sim["fallen"], sim["deadline_misses"]) == (False, 3)

    # the operator's status, re-published each tick, is logged once per change (plus once more if a
    # subscription lands while the first line is in flight): calibrating is a warning (Log level 3)
    assert 1 <= len(first_logs) <= 2, [m.message for m in first_logs]
    assert {(m.message, m.name, m.level) for m in first_logs} == {(OPERATOR, "teleop", 3)}
    late_logs = late.messages.get(fx.OPERATOR_TOPIC, [])
    assert [(m.message, m.name, m.level) for m in late_logs] == [(OPERATOR, "teleop", 3)]

    # the Foxglove server and DDS stay on loopback
    listening = [c for c in conns if c.status == psutil.CONN_LISTEN]
    assert any(c.laddr.port == port for c in listening)
    for c in conns:
        assert ipaddress.ip_address(c.laddr.ip).is_loopback, f"socket bound to {c.laddr}"

"""/tf and /robot_description in recorded bags (top_motion.bag.tf and the bag_recorder), read
back with a plain ROS 2 Jazzy typestore and the MCAP schema records, as Foxglove reads them."""

from __future__ import annotations

import os
import threading
import time
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest
import rclpy
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import Imu, JointState

from top_core.link_frames import LinkFrames
from top_core.robots import get_robot
from top_core.rotations import quat_wxyz_to_matrix
from top_motion.bag import AtomicBagWriter
from top_motion.bag.tf import DESCRIPTION_TOPIC, GROUND_TRUTH_TOPIC, IMU_TOPIC, JOINT_STATES_TOPIC, TF_TOPIC, TfWriter
from top_ros import qos
from top_ros.conversions import ns_to_stamp

ROBOT = get_robot()
JAZZY = get_typestore(Stores.ROS2_JAZZY)  # what any ROS 2 tool reads the bag with
BASE_POS = np.array([0.2, 0.1, 0.77])
BASE_QUAT = np.array([np.cos(0.25), 0.0, 0.0, np.sin(0.25)])


@pytest.fixture(scope="module")
def frames():
    return LinkFrames.for_robot(ROBOT)


def _pose(k: int) -> np.ndarray:
    q = ROBOT.default_positions.copy()
    q[ROBOT.upper_indices] += 0.3 * np.sin(0.2 * k)
    return q


def _read(path):
    """({topic: [(log ns, message)]}, {topic: connection}) of a bag."""
    out: dict[str, list] = {}
    with Reader(path) as r:
        conns = {c.topic: c for c in r.connections}
        for c, t, raw in r.messages():
            out.setdefault(c.topic, []).append((t, JAZZY.deserialize_cdr(raw, c.msgtype)))
    return out, conns


def _mcap_schemas(path) -> dict[str, str]:
    from mcap.reader import make_reader

    (f,) = [p for p in os.listdir(path) if p.endswith(".mcap")]
    with open(os.path.join(path, f), "rb") as fh:
        summary = make_reader(fh).get_summary()
    return {s.name: s.encoding for s in summary.schemas.values()}


def _check_tf(frames, tf, q, base_pos, base_quat):
    """One TFMessage: every link, composed to the world poses MuJoCo computes for (q, base)."""
    rm = frames.rm
    data = mujoco.MjData(rm.model)
    data.qpos[:] = rm.model.qpos0
    data.qpos[0:3], data.qpos[3:7], data.qpos[rm.qpos_idx] = base_pos, base_quat, q
    mujoco.mj_kinematics(rm.model, data)
    world = {"world": (np.eye(3), np.zeros(3))}
    for t in tf.transforms:
        r, p = world[t.header.frame_id]
        rot, tr = t.transform.rotation, t.transform.translation
        world[t.child_frame_id] = (
            r @ quat_wxyz_to_matrix(np.array([rot.w, rot.x, rot.y, rot.z])),
            p + r @ np.array([tr.x, tr.y, tr.z]),
        )
    assert [t.child_frame_id for t in tf.transforms] == list(frames.links)
    for b in range(1, rm.model.nbody):
        np.testing.assert_allclose(world[rm.model.body(b).name][1], data.xpos[b], atol=1e-9)


def _check_description(msg, frames):
    urdf = ET.fromstring(msg.data)
    assert [link.get("name") for link in urdf.findall("link")] == list(frames.links)
    meshes = [m.get("filename") for m in urdf.iter("mesh")]
    assert meshes and all(os.path.isfile(m[len("file://") :]) for m in meshes)


def _header(store, ns):
    T = store.types
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id="world"
    )


def test_tf_writer_turns_states_into_transforms_and_a_description(tmp_path, frames):
    T = JAZZY.types
    with AtomicBagWriter(tmp_path / "bag") as w:
        tf = TfWriter(w, frames)
        store = w.store

        def cdr(msg, typename):
            return bytes(store.serialize_cdr(msg, typename))

        def gt(ns):
            pose = T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=BASE_POS[0], y=BASE_POS[1], z=BASE_POS[2]),
                orientation=T["geometry_msgs/msg/Quaternion"](
                    w=BASE_QUAT[0], x=BASE_QUAT[1], y=BASE_QUAT[2], z=BASE_QUAT[3]
                ),
            )
            twist = T["geometry_msgs/msg/Twist"](
                linear=T["geometry_msgs/msg/Vector3"](x=0, y=0, z=0),
                angular=T["geometry_msgs/msg/Vector3"](x=0, y=0, z=0),
            )
            msg = T["nav_msgs/msg/Odometry"](
                header=_header(store, ns),
                child_frame_id=ROBOT.base_body,
                pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
            )
            return cdr(msg, "nav_msgs/msg/Odometry")

        def js(ns, q):
            msg = T["sensor_msgs/msg/JointState"](
                header=_header(store, ns),
                name=list(ROBOT.joint_names),
                position=q,
                velocity=np.zeros(0),
                effort=np.zeros(0),
            )
            return cdr(msg, "sensor_msgs/msg/JointState")

        n = tf.feed(GROUND_TRUTH_TOPIC, gt(980_000_000), 0)  # a base pose seen before the first state
        for k in range(5):  # the simulator's order: joint state, then the base pose of its stamp
            ns = 10**9 + k * 20_000_000
            n += tf.feed(JOINT_STATES_TOPIC, js(ns, _pose(k)), ns)
            n += tf.feed(GROUND_TRUTH_TOPIC, gt(ns), ns + 1)
        assert tf.feed("/sim/status", b"", 0) == 0  # not a robot-state topic
        n += tf.flush(2 * 10**9)
        assert n == tf.written == 5
    msgs, conns = _read(tmp_path / "bag")
    assert conns[TF_TOPIC].msgtype == "tf2_msgs/msg/TFMessage"
    assert conns[DESCRIPTION_TOPIC].msgtype == "std_msgs/msg/String"
    assert _mcap_schemas(tmp_path / "bag") == {"tf2_msgs/msg/TFMessage": "ros2msg", "std_msgs/msg/String": "ros2msg"}
    ((desc_t, desc),) = msgs[DESCRIPTION_TOPIC]
    assert desc_t <= msgs[TF_TOPIC][0][0]  # the description comes first
    _check_description(desc, frames)
    stamps = [
        m.transforms[0].header.stamp.sec * 10**9 + m.transforms[0].header.stamp.nanosec for _, m in msgs[TF_TOPIC]
    ]
    assert stamps == [10**9 + k * 20_000_000 for k in range(5)]
    for k, (_, m) in enumerate(msgs[TF_TOPIC]):
        _check_tf(frames, m, _pose(k), BASE_POS, BASE_QUAT)


def test_tf_writer_rejects_a_state_it_cannot_place(tmp_path, frames):
    from top_core.errors import InvalidInputError

    T = JAZZY.types
    with AtomicBagWriter(tmp_path / "bag") as w:
        tf = TfWriter(w, frames)
        bad = T["sensor_msgs/msg/JointState"](
            header=_header(w.store, 0), name=["elbow"], position=np.zeros(1), velocity=np.zeros(0), effort=np.zeros(0)
        )
        with pytest.raises(InvalidInputError, match="unknown joint name"):
            tf.feed(JOINT_STATES_TOPIC, bytes(w.store.serialize_cdr(bad, "sensor_msgs/msg/JointState")), 0)
        assert tf.written == 0


# ----------------------------------------------------------------- the recorder node


def _recorder(ctx, out, topics, **params):
    from top_motion.bag_recorder_node import BagRecorder

    overrides = [Parameter("topics", value=list(topics)), Parameter("output", value=str(out))]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    return BagRecorder(context=ctx, parameter_overrides=overrides)


def _record(ctx, out, ticks: int, **params):
    """A recorder of /joint_states (and an IMU it does not record) fed `ticks` simulator ticks."""
    src = rclpy.create_node("state_source", context=ctx)
    pubs = {
        JOINT_STATES_TOPIC: src.create_publisher(JointState, JOINT_STATES_TOPIC, qos.CONTROL),
        IMU_TOPIC: src.create_publisher(Imu, IMU_TOPIC, qos.CONTROL),
        GROUND_TRUTH_TOPIC: src.create_publisher(Odometry, GROUND_TRUTH_TOPIC, qos.CONTROL),
    }
    rec = _recorder(ctx, out, [JOINT_STATES_TOPIC], types="sensor_msgs/msg/JointState", **params)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(rec)
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.02)

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    try:
        deadline = time.monotonic() + 30
        wanted = pubs if rec.tf is not None else {JOINT_STATES_TOPIC: pubs[JOINT_STATES_TOPIC]}
        while not all(p.get_subscription_count() >= 1 for p in wanted.values()):
            assert time.monotonic() < deadline, "the recorder never subscribed"
            time.sleep(0.005)  # polling a condition, not a fixed wait

        def ground_truth(ns):
            gt = Odometry()
            gt.header.stamp = ns_to_stamp(ns)
            p, o = gt.pose.pose.position, gt.pose.pose.orientation
            p.x, p.y, p.z = map(float, BASE_POS)
            o.w, o.z = float(BASE_QUAT[0]), float(BASE_QUAT[3])
            pubs[GROUND_TRUTH_TOPIC].publish(gt)

        if rec.tf is not None:  # the simulator has published a base pose before the first state
            ground_truth(980_000_000)
            while rec.tf.sync.source_for(10**9) != "ground_truth":
                assert time.monotonic() < deadline, "the recorder never read /sim/ground_truth"
                time.sleep(0.005)
        for k in range(ticks):
            ns = 10**9 + k * 20_000_000
            stamp = ns_to_stamp(ns)
            js = JointState(name=list(ROBOT.joint_names), position=_pose(k).tolist())
            js.header.stamp = stamp
            pubs[JOINT_STATES_TOPIC].publish(js)
            imu = Imu()
            imu.header.stamp = stamp
            imu.orientation.w, imu.orientation.z = float(BASE_QUAT[0]), float(BASE_QUAT[3])
            pubs[IMU_TOPIC].publish(imu)
            ground_truth(ns)
        deadline = time.monotonic() + 30
        while rec.written[JOINT_STATES_TOPIC] < ticks or (rec.tf is not None and rec.tf.written < ticks):
            assert time.monotonic() < deadline, f"recorded {rec.counts()}"
            time.sleep(0.01)
    finally:
        stop.set()
        spinner.join()
    path = rec.finish()
    counts = rec.counts()
    ex.shutdown()
    rec.destroy_node()
    src.destroy_node()
    return path, counts


def test_a_recorded_session_has_the_robots_transforms_and_description(ctx, tmp_path, frames):
    ticks = 20
    path, counts = _record(ctx, tmp_path / "rec", ticks)
    assert counts == {JOINT_STATES_TOPIC: {"received": ticks, "written": ticks, "failed": 0}}  # /tf counted apart
    msgs, conns = _read(path)
    assert sorted(conns) == sorted([JOINT_STATES_TOPIC, TF_TOPIC, DESCRIPTION_TOPIC])  # the base topics: read only
    _check_description(msgs[DESCRIPTION_TOPIC][0][1], frames)
    tfs = [m for _, m in msgs[TF_TOPIC]]
    stamps = [m.transforms[0].header.stamp.sec * 10**9 + m.transforms[0].header.stamp.nanosec for m in tfs]
    assert stamps == [10**9 + k * 20_000_000 for k in range(ticks)]
    for k, m in enumerate(tfs):  # the base from the ground truth, which is not recorded
        _check_tf(frames, m, _pose(k), BASE_POS, BASE_QUAT)


def test_a_recorder_with_tf_off_records_only_its_topics(ctx, tmp_path):
    path, counts = _record(ctx, tmp_path / "rec", 3, tf=False)
    _, conns = _read(path)
    assert sorted(conns) == [JOINT_STATES_TOPIC] and counts[JOINT_STATES_TOPIC]["written"] == 3

"""The robot's transforms and description in a recorded bag, so that Foxglove (or RViz) shows
the robot moving in 3D (no rclpy, no tf2: rosbags' type store has tf2_msgs).

- ``/tf`` (``tf2_msgs/msg/TFMessage``): for every joint state, every link in its parent's frame
  (world -> base -> ... -> link, :mod:`top_core.link_frames`), stamped like the joint state; the
  base pose from /sim/ground_truth when it is published, else the /imu orientation with the feet
  on the floor.
- ``/robot_description`` (``std_msgs/msg/String``): the URDF of the model
  (:func:`top_core.visual_model.robot_urdf`; its meshes are ``file://`` URLs of this machine),
  written once, just before the first /tf message, with a latched (transient local) QoS.
"""

from __future__ import annotations

from collections.abc import Iterable

from top_core.link_frames import BaseSync, LinkFrames, RobotState
from top_core.visual_model import robot_urdf
from top_motion.bag.layout import STRING_TYPE

TF_TOPIC = "/tf"
TF_TYPE = "tf2_msgs/msg/TFMessage"
DESCRIPTION_TOPIC = "/robot_description"
JOINT_STATES_TOPIC = "/joint_states"
JOINT_STATE_TYPE = "sensor_msgs/msg/JointState"
GROUND_TRUTH_TOPIC = "/sim/ground_truth"
ODOMETRY_TYPE = "nav_msgs/msg/Odometry"
IMU_TOPIC = "/imu"
IMU_TYPE = "sensor_msgs/msg/Imu"
# the topics a TfWriter reads, with their types
STATE_TOPICS = {JOINT_STATES_TOPIC: JOINT_STATE_TYPE, GROUND_TRUTH_TOPIC: ODOMETRY_TYPE, IMU_TOPIC: IMU_TYPE}


def _latched_qos():
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    zero = QosTime(0, 0)
    return Qos(
        QosHistory.KEEP_LAST,
        1,
        QosReliability.RELIABLE,
        QosDurability.TRANSIENT_LOCAL,
        zero,
        zero,
        QosLiveliness.AUTOMATIC,
        zero,
        False,
    )


def _stamp_ns(header) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def tf_message(store, frames: LinkFrames, state: RobotState):
    """The rosbags TFMessage of one robot state (serialize with ``store.serialize_cdr``)."""
    T = store.types
    stamp = T["builtin_interfaces/msg/Time"](
        sec=int(state.stamp_ns // 1_000_000_000), nanosec=int(state.stamp_ns % 1_000_000_000)
    )
    out = []
    for x in frames.transforms(state.q, state.base):
        w, qx, qy, qz = (float(v) for v in x.rotation)
        out.append(
            T["geometry_msgs/msg/TransformStamped"](
                header=T["std_msgs/msg/Header"](stamp=stamp, frame_id=x.parent),
                child_frame_id=x.child,
                transform=T["geometry_msgs/msg/Transform"](
                    translation=T["geometry_msgs/msg/Vector3"](
                        x=float(x.translation[0]), y=float(x.translation[1]), z=float(x.translation[2])
                    ),
                    rotation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=w),
                ),
            )
        )
    return T[TF_TYPE](transforms=out)


class TfWriter:
    """Writes /tf and /robot_description into an open :class:`~top_motion.bag.AtomicBagWriter`
    from the serialized robot-state messages a recorder receives.

        tf = TfWriter(writer, LinkFrames.for_robot(robot))
        tf.feed(topic, cdr_bytes, log_time_ns)     # any topic of STATE_TOPICS; others are ignored
        tf.flush(log_time_ns)                      # before closing the bag

    ``feed`` raises InvalidInputError for a message it cannot use (unknown joint, NaN).
    """

    def __init__(self, writer, frames: LinkFrames, *, max_base_age: float = 0.5):
        self.writer = writer
        self.store = writer.store
        self.frames = frames
        self.sync = BaseSync(frames, max_age=max_base_age)
        self.written = 0
        self._tf = None

    def _write(self, states: Iterable[RobotState], log_time_ns: int) -> int:
        n = 0
        for s in states:
            if self._tf is None:
                description = self.writer.add_topic(DESCRIPTION_TOPIC, STRING_TYPE, qos=_latched_qos())
                text = self.store.types[STRING_TYPE](data=robot_urdf(self.frames.rm))
                self.writer.write(description, log_time_ns, self.store.serialize_cdr(text, STRING_TYPE))
                self._tf = self.writer.add_topic(TF_TOPIC, TF_TYPE)
            self.writer.write(
                self._tf, log_time_ns, self.store.serialize_cdr(tf_message(self.store, self.frames, s), TF_TYPE)
            )
            n += 1
        self.written += n
        return n

    def feed(self, topic: str, data: bytes | memoryview, log_time_ns: int) -> int:
        """Number of /tf messages this message completed (and wrote)."""
        typename = STATE_TOPICS.get(topic)
        if typename is None:
            return 0
        msg = self.store.deserialize_cdr(bytes(data), typename)
        stamp = _stamp_ns(msg.header)
        if topic == JOINT_STATES_TOPIC:
            states = self.sync.joint_state(stamp, self.frames.joint_positions(msg.name, msg.position))
        elif topic == GROUND_TRUTH_TOPIC:
            p, o = msg.pose.pose.position, msg.pose.pose.orientation
            states = self.sync.ground_truth(stamp, (p.x, p.y, p.z), (o.w, o.x, o.y, o.z))
        else:
            o = msg.orientation
            states = self.sync.imu(stamp, (o.w, o.x, o.y, o.z))
        return self._write(states, log_time_ns)

    def flush(self, log_time_ns: int) -> int:
        return self._write(self.sync.flush(), log_time_ns)

"""Message <-> value conversions. Every callback goes message -> validated value -> core call."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Quaternion

from top_core.errors import InvalidInputError
from top_core.rotations import IDENTITY_6D
from top_msgs.msg import HumanPose, MotionFrame


def stamp_to_ns(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns: int) -> Time:
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def seconds_to_ns(t: float) -> int:
    return int(round(t * 1e9))


def seconds_to_stamp(t: float) -> Time:
    return ns_to_stamp(seconds_to_ns(t))


def stamp_to_seconds(stamp: Time) -> float:
    return stamp_to_ns(stamp) * 1e-9


def finite_array(name: str, values: Sequence[float], length: int | None = None) -> np.ndarray:
    """Array from a message field; raises InvalidInputError naming the field on NaN/inf or length."""
    a = np.asarray(values, dtype=np.float64)
    if length is not None and a.shape != (length,):
        raise InvalidInputError(f"{name} has {a.size} values, expected {length}")
    if not np.all(np.isfinite(a)):
        raise InvalidInputError(f"{name} contains NaN or infinite values")
    return a


def named_joint_array(
    field: str, names: Sequence[str], values: Sequence[float], expected: Sequence[str], allow_subset: bool = False
) -> np.ndarray:
    """Reorder a named joint array into ``expected`` order, validating names, lengths, finiteness."""
    names = list(names)
    if len(values) != len(names):
        raise InvalidInputError(f"{field} has {len(values)} values for {len(names)} joint names")
    unknown = [n for n in names if n not in expected]
    if unknown:
        raise InvalidInputError(f"{field}: unknown joint name(s) {unknown}; expected names from {list(expected)}")
    if len(set(names)) != len(names):
        raise InvalidInputError(f"{field}: duplicate joint names")
    missing = [n for n in expected if n not in names]
    if missing and not allow_subset:
        raise InvalidInputError(f"{field}: missing joint(s) {missing}")
    a = finite_array(field, values)
    index = {n: i for i, n in enumerate(names)}
    return np.array([a[index[n]] for n in expected])


def motion_frame_msg(
    stamp: Time,
    *,
    source_id: str,
    frame_index: int,
    source_time: float,
    live: bool,
    last_frame: bool,
    joint_names: Sequence[str],
    position: Sequence[float],
    velocity: Sequence[float],
    base_orientation_6d: Sequence[float] | np.ndarray = IDENTITY_6D,
    root_position: Sequence[float] = (0.0, 0.0, 0.0),
) -> MotionFrame:
    """One reference frame on /reference/motion, in the pelvis frame (default: the base upright
    at the origin, as a fixed-root source such as teleoperation has it)."""
    msg = MotionFrame()
    msg.header.stamp = stamp
    msg.header.frame_id = "pelvis"
    msg.source_id = source_id
    msg.frame_index = int(frame_index)
    msg.source_time = float(source_time)
    msg.live = bool(live)
    msg.last_frame = bool(last_frame)
    msg.joint_names = list(joint_names)
    msg.position = np.asarray(position, dtype=np.float64).tolist()
    msg.velocity = np.asarray(velocity, dtype=np.float64).tolist()
    msg.base_orientation_6d = np.asarray(base_orientation_6d, dtype=np.float64).tolist()
    msg.root_position = np.asarray(root_position, dtype=np.float64).tolist()
    return msg


def human_pose_msg(
    stamp: Time, names: Sequence[str], positions, orientations=None, confidence=None, frame_id: str = "operator"
) -> HumanPose:
    """An operator pose: keypoint positions (K, 3) m, optional orientations (K, 4) x, y, z, w
    and confidences (K,)."""
    msg = HumanPose()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.keypoint_names = list(names)
    msg.positions = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in positions]
    if orientations is not None:
        msg.orientations = [
            Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])) for q in orientations
        ]
    if confidence is not None:
        msg.confidence = [float(c) for c in confidence]
    return msg


def human_pose_fields(msg: HumanPose) -> tuple[list[str], list[tuple], list[tuple] | None, list[float] | None, float]:
    """(names, positions, orientations or None, confidence or None, stamp s) of a HumanPose;
    raises InvalidInputError when the positions do not match the keypoint names."""
    names = list(msg.keypoint_names)
    pos = [(p.x, p.y, p.z) for p in msg.positions]
    if len(pos) != len(names):
        raise InvalidInputError(f"HumanPose has {len(pos)} positions for {len(names)} keypoint names")
    ori = [(q.x, q.y, q.z, q.w) for q in msg.orientations] or None
    return names, pos, ori, list(msg.confidence) or None, stamp_to_seconds(msg.header.stamp)

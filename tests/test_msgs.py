"""top_msgs round trips through CDR serialisation, and the contracts' invariants."""

import math

import pytest
from rclpy.serialization import deserialize_message, serialize_message

from top_msgs.msg import (
    HumanPose,
    JointCommand,
    MotionClip,
    MotionFrame,
    MotionTarget,
    NodeStatus,
    SimStatus,
    StabilityState,
)
from top_msgs.srv import Push, Reset


def frame():
    m = MotionFrame()
    m.source_id = "T/dance/0001"
    m.frame_index = 7
    m.source_time = 0.07
    m.joint_names = ["waist_yaw_joint", "left_elbow_joint"]
    m.position = [0.1, -0.2]
    m.velocity = [1.0, math.pi]
    m.base_orientation_6d = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0]
    m.root_position = [0.0, 0.0, 0.78]
    m.last_frame = True
    return m


def roundtrip(msg):
    return deserialize_message(serialize_message(msg), type(msg))


def test_motion_frame_and_clip_round_trip():
    f = frame()
    assert roundtrip(f) == f
    c = MotionClip(frame=f, z=[0.5] * 64, encoder_id="abc", window_half=15, future_padded=True)
    back = roundtrip(c)
    assert back == c and len(back.z) == 64 and back.frame.source_id == "T/dance/0001"


@pytest.mark.parametrize(
    "msg",
    [
        JointCommand(joint_names=["a"], position=[1.0], velocity=[0.0], kp=[10.0], kd=[1.0], effort=[0.0]),
        MotionTarget(
            mode="top",
            joint_names=["a"],
            position=[0.1],
            velocity=[0.2],
            playhead=1.5,
            applied_dt=0.03,
            dt_chunk=[0.03] * 10,
            slow_factor=3.0,
            lag=0.2,
            holding=True,
            hold_reason="starved",
        ),
        StabilityState(zml_distance=0.05, zmp_inside=True, zmp_valid=True, left_contacts=4),
        HumanPose(keypoint_names=["left_wrist"], confidence=[0.9]),
        SimStatus(
            mode="lockstep",
            episode_id=3,
            watchdog_state=SimStatus.WATCHDOG_DAMPING,
            rejected_non_finite=2,
            state_hash="00ff",
        ),
        NodeStatus(node_name="x", ready=True, messages_in=5),
    ],
)
def test_round_trips(msg):
    assert roundtrip(msg) == msg


def test_services_exist_with_their_fields():
    assert hasattr(Reset.Request(), "clear_fault") and hasattr(Reset.Response(), "episode_id")
    assert hasattr(Push.Request(), "delta_velocity") and hasattr(Push.Request(), "duration")

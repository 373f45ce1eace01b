"""Link transforms against MuJoCo's own kinematics, reference hands, standing base, and the
pairing of joint states with base poses."""

import mujoco
import numpy as np
import pytest

from top_core.errors import ConfigError, InvalidInputError
from top_core.link_frames import BasePose, BaseSync, LinkFrames, quat_mul
from top_core.model import RobotModel
from top_core.robots import get_robot
from top_core.rotations import quat_wxyz_to_matrix


@pytest.fixture(scope="module")
def frames():
    return LinkFrames.for_robot(get_robot())


def _yaw_tilt(yaw, roll):
    qz = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    qx = np.array([np.cos(roll / 2), np.sin(roll / 2), 0.0, 0.0])
    return quat_mul(qz, qx)


def _random_pose(robot, rng):
    return rng.uniform(robot.lower_limits * 0.5, robot.upper_limits * 0.5)


def _compose(transforms):
    """World poses {frame: (R, p)} from a parent-first list of transforms."""
    world = {"world": (np.eye(3), np.zeros(3))}
    for t in transforms:
        r, p = world[t.parent]
        world[t.child] = (r @ quat_wxyz_to_matrix(t.rotation), p + r @ t.translation)
    return world


def test_transforms_compose_to_mujocos_body_poses(frames):
    robot = frames.robot
    rm = frames.rm
    rng = np.random.default_rng(0)
    data = mujoco.MjData(rm.model)
    for _ in range(3):
        q = _random_pose(robot, rng)
        base = BasePose(np.array([0.3, -0.2, 0.75]), _yaw_tilt(rng.uniform(-3, 3), 0.1), "ground_truth")
        tree = frames.transforms(q, base)
        assert [t.child for t in tree] == list(frames.links)  # every link once, parents first
        assert (tree[0].parent, tree[0].child) == ("world", robot.base_body)
        world = _compose(tree)
        data.qpos[:] = rm.model.qpos0
        data.qpos[0:3], data.qpos[3:7], data.qpos[rm.qpos_idx] = base.position, base.orientation, q
        mujoco.mj_kinematics(rm.model, data)
        for b in range(1, rm.model.nbody):
            r, p = world[rm.model.body(b).name]
            np.testing.assert_allclose(p, data.xpos[b], atol=1e-9)
            np.testing.assert_allclose(r, data.xmat[b].reshape(3, 3), atol=1e-9)


def test_joint_positions_fill_the_default_pose_and_reject_bad_input(frames):
    robot = frames.robot
    upper = list(robot.upper_joint_names)
    q = frames.joint_positions(upper, np.full(len(upper), 0.1))
    np.testing.assert_array_equal(q[robot.upper_indices], 0.1)
    np.testing.assert_array_equal(q[robot.leg_indices], robot.default_positions[robot.leg_indices])
    with pytest.raises(InvalidInputError, match="unknown joint name.*'elbow'.*expected names from"):
        frames.joint_positions(["elbow"], [0.0])
    with pytest.raises(InvalidInputError, match="2 positions for 1 joint names"):
        frames.joint_positions(upper[:1], [0.0, 1.0])
    with pytest.raises(InvalidInputError, match="NaN"):
        frames.joint_positions(upper[:1], [float("nan")])
    with pytest.raises(InvalidInputError, match="duplicate"):
        frames.joint_positions(upper[:1] * 2, [0.0, 0.0])


def test_hands_are_the_palm_sites_in_the_base_frame(frames):
    rm = frames.rm
    q = _random_pose(frames.robot, np.random.default_rng(1))
    base = BasePose(np.array([1.0, 2.0, 0.7]), _yaw_tilt(0.8, 0.2), "ground_truth")
    data = mujoco.MjData(rm.model)
    data.qpos[:] = rm.model.qpos0
    data.qpos[0:3], data.qpos[3:7], data.qpos[rm.qpos_idx] = base.position, base.orientation, q
    mujoco.mj_kinematics(rm.model, data)
    expected = (data.site_xpos[rm.hand_sites] - base.position) @ quat_wxyz_to_matrix(base.orientation)
    np.testing.assert_allclose(frames.hand_positions(q), expected, atol=1e-9)


def test_standing_base_puts_the_feet_on_the_floor(frames):
    robot = frames.robot
    stand = frames.standing_base(robot.default_positions)
    assert stand.source == "default"
    np.testing.assert_allclose(stand.position, frames.rm.default_qpos()[0:3], atol=1e-9)
    tilted = frames.standing_base(robot.default_positions, _yaw_tilt(0.0, 0.2), "imu")
    assert tilted.source == "imu"
    rm = frames.rm
    data = mujoco.MjData(rm.model)
    data.qpos[:] = rm.model.qpos0
    data.qpos[0:3], data.qpos[3:7], data.qpos[rm.qpos_idx] = (
        tilted.position,
        tilted.orientation,
        robot.default_positions,
    )
    mujoco.mj_kinematics(rm.model, data)
    lowest = min(data.geom_xpos[g][2] - rm.model.geom_size[g][0] for g in rm.foot_geoms)
    assert abs(lowest) < 1e-9
    with pytest.raises(InvalidInputError, match="base orientation has norm"):
        frames.standing_base(robot.default_positions, (0.0, 0.0, 0.0, 0.0))


def test_a_model_without_a_free_base_is_refused():
    with pytest.raises(ConfigError, match="free base"):
        LinkFrames(RobotModel.build(get_robot(), fixed_base=True))


# ----------------------------------------------------------------- pairing
Q0 = get_robot().default_positions
GT_POS = np.array([0.1, 0.2, 0.78])
YAW = _yaw_tilt(0.3, 0.0)


def test_a_joint_state_waits_for_the_ground_truth_of_its_stamp(frames):
    sync = BaseSync(frames)
    assert sync.joint_state(10, Q0) != []  # nothing seen yet: standing, at once
    assert sync.ground_truth(10, GT_POS, YAW) == []
    assert sync.joint_state(20, Q0) == []  # the ground truth of 20 is still to come
    assert sync.imu(20, YAW) == []  # ground truth is fresh: the IMU does not answer for it
    (s,) = sync.ground_truth(20, GT_POS + 1.0, YAW)
    assert (s.stamp_ns, s.base.source) == (20, "ground_truth")
    np.testing.assert_array_equal(s.base.position, GT_POS + 1.0)


def test_a_joint_state_whose_base_never_comes_goes_out_with_the_next_one(frames):
    sync = BaseSync(frames)
    sync.ground_truth(10, GT_POS, YAW)
    assert sync.joint_state(20, Q0) == []
    (s,) = sync.joint_state(30, Q0)  # 20 with the newest ground truth (10); 30 waits
    assert s.stamp_ns == 20 and s.base.source == "ground_truth"
    (last,) = sync.flush()
    assert last.stamp_ns == 30 and sync.flush() == []


def test_without_ground_truth_the_imu_orients_a_standing_base(frames):
    sync = BaseSync(frames, max_age=0.5)
    sync.ground_truth(0, GT_POS, YAW)
    sync.imu(int(2e9), YAW)
    assert sync.source_for(int(2e9)) == "imu"  # the ground truth is 2 s old: stale
    assert sync.joint_state(int(2e9), Q0)[0].base.source == "imu"
    assert sync.joint_state(int(9e9), Q0)[0].base.source == "default"
    with pytest.raises(InvalidInputError, match="IMU orientation"):
        sync.imu(0, (float("nan"), 0.0, 0.0, 1.0))
    with pytest.raises(InvalidInputError, match="ground truth position"):
        sync.ground_truth(0, (0.0, float("inf"), 0.0), YAW)
    with pytest.raises(ConfigError, match="max_age"):
        BaseSync(frames, max_age=float("nan"))

"""The retargeting's mink IK (top_teleop.arm_ik): its model, its pointing task, and the limits
it enforces (joint positions, joint speeds, the arms' distance to the torso)."""

import mujoco
import numpy as np
import pytest

from top_core.errors import ConfigError, InvalidInputError
from top_core.robots import get_robot
from top_motion.kinematics import SIDES, UpperBodyKinematics
from top_teleop.arm_ik import PointingTask
from top_teleop.retarget import ArmTargets, RetargetConfig, Retargeter

ROBOT = get_robot()


@pytest.fixture(scope="module")
def kin():
    return UpperBodyKinematics(ROBOT)


@pytest.fixture(scope="module")
def rt(kin):
    return Retargeter(kinematics=kin)


@pytest.fixture(scope="module")
def rt_exact(kin):
    """No posture pull and no early stop: consistent targets are met exactly."""
    return Retargeter(config=RetargetConfig(posture_weight=0.0, step_tolerance=0.0), kinematics=kin)


def random_poses(rt, n, seed=0):
    return np.random.default_rng(seed).uniform(rt.lower, rt.upper, (n, len(rt.rest)))


def torso_frame_points(rt, q):
    """Elbows, wrists and hand sites of the retargeter's full model, in its torso frame."""
    p = rt.points(q)
    r, c = p["torso_rotation"], p["torso"]
    return np.concatenate([(p[k] - c) @ r for k in ("elbow", "wrist", "hand")])


def ik_points(ik, q):
    ik.set_q(q)
    d = ik.configuration.data
    world = np.concatenate([d.xpos[ik.elbow_body], d.xpos[ik.wrist_body], d.site_xpos[ik.hand_site]])
    return (world - ik._torso_pos) @ ik._torso_rot


def test_arm_model_matches_the_full_model_in_the_torso_frame(rt):
    ik = rt.ik
    assert ik.model.nv == 14 and ik.model.nq == 14  # the arms only: no base, legs or waist
    for q in random_poses(rt, 20):
        np.testing.assert_allclose(ik_points(ik, q), torso_frame_points(rt, q), atol=1e-9)
    jid = [mujoco.mj_name2id(ik.model, mujoco.mjtObj.mjOBJ_JOINT, rt.joint_names[i]) for i in ik._upper]
    np.testing.assert_array_equal(ik.model.jnt_range[jid], np.c_[rt.kin.lower, rt.kin.upper][ik._upper])


def test_pointing_task_jacobian_matches_finite_differences(rt):
    ik = rt.ik
    conf = ik.configuration
    task = ik.pointing_tasks[0]
    task.set_target(np.array([0.3, -0.2, -1.0]))
    q0 = random_poses(rt, 1, seed=3)[0]
    ik.set_q(q0)
    jac = task.compute_jacobian(conf).copy()
    e0 = task.compute_error(conf).copy()
    base = conf.q.copy()
    eps = 1e-6
    fd = np.zeros_like(jac)
    for k in range(ik.model.nv):
        qpos = base.copy()
        qpos[k] += eps
        conf.update(qpos)
        fd[:, k] = (task.compute_error(conf) - e0) / eps
    np.testing.assert_allclose(jac, fd, atol=1e-5)
    with pytest.raises(InvalidInputError, match="no length"):
        task.set_target(np.zeros(3))
    with pytest.raises(InvalidInputError, match="bodies"):
        PointingTask(ik.model, ik.model.nbody, 0, 1.0)


def targets_of(rt, q, waist=None):
    """Exact torso-frame targets (elbows, wrists, hand rotations) of upper pose ``q``."""
    p = torso_frame_points(rt, q)
    r = rt.points(q)
    rots = tuple(r["torso_rotation"].T @ r["hand_rotation"][i] for i in range(2))
    return ArmTargets(rt.rest[rt.waist] if waist is None else waist, p[0:2], p[2:4], rots, (None, None))


def test_reachable_targets_are_reached_and_errors_reported(rt_exact):
    rt = rt_exact
    worst, tried = 0.0, 0
    for q in random_poses(rt, 60, seed=5):
        q[rt.waist] = rt.rest[rt.waist]
        if arm_torso_distance(rt.ik, q) < 0.03:
            continue  # through or against the torso: the collision limit's case
        tried += 1
        start = np.clip(q + 0.05, rt.lower, rt.upper)
        sol = rt.solve(targets_of(rt, q), q_init=start, iterations=30, dt=1.0)
        worst = max(worst, sol.wrist_error)
        assert sol.hand_error < 1e-3
        np.testing.assert_allclose(ik_points(rt.ik, sol.q)[2:4], targets_of(rt, q).wrist, atol=1e-4)
    assert worst < 1e-4 and tried >= 10


def test_one_frame_moves_no_joint_faster_than_its_velocity_limit(rt, rt_exact):
    q_far = rt.rest.copy()
    for s in SIDES:
        q_far[rt.kin.role[s]["shoulder_pitch"]] = -1.5  # arms forward, 1.7 rad from rest
    dt = 0.01
    sol = rt.solve(targets_of(rt, q_far), q_init=rt.rest, dt=dt)
    step = np.abs(sol.q - rt.rest)
    assert np.all(step <= rt.kin.velocity_limits * dt + 1e-9)
    assert step.max() > 0.5 * (rt.kin.velocity_limits * dt).min()  # it does move, at the bound
    # given the time, the same targets are reached
    assert rt_exact.solve(targets_of(rt, q_far), q_init=rt.rest, iterations=40, dt=1.0).wrist_error < 1e-4


def test_solutions_stay_inside_the_shrunk_joint_limits(rt):
    q = rt.rest.copy()
    far = targets_of(rt, q)
    # wrists far beyond reach, straight above and behind the shoulders
    wrist = rt.shoulder_t + np.array([-1.0, 0.0, 1.0])
    sol = rt.solve(ArmTargets(far.waist, far.elbow, wrist, (None, None), (None, None)), iterations=50, dt=1.0)
    assert np.all((rt.lower - 1e-9 <= sol.q) & (sol.q <= rt.upper + 1e-9))
    assert sol.wrist_error > 0.3


def arm_torso_distance(ik, q):
    ik.set_q(q)
    m, d = ik.model, ik.configuration.data
    fromto = np.zeros(6)
    return min(mujoco.mj_geomDistance(m, d, a, b, 1.0, fromto) for a, b in ik._collision.geom_id_pairs)


def test_arms_keep_their_distance_from_the_torso(rt):
    """A wrist target inside the chest: the IK stops the arm at ``collision_distance``."""
    ik = rt.ik
    ik.set_q(rt.rest)
    torso_geoms = ik.collision_pairs[0][1]
    chest = (ik.configuration.data.geom_xpos[torso_geoms[0]] - ik._torso_pos) @ ik._torso_rot
    rest_targets = targets_of(rt, rt.rest)
    wrist = np.array([chest + [0.0, 0.03, 0.0], chest - [0.0, 0.03, 0.0]])
    goal = ArmTargets(rest_targets.waist, rest_targets.elbow, wrist, (None, None), (None, None))
    q, closest = rt.rest.copy(), []
    for _ in range(100):  # one second of frames, warm-started
        q = rt.solve(goal, q_init=q).q
        closest.append(arm_torso_distance(ik, q))
    # NOTE: the limit is linearised on mesh hulls: a large first step may overshoot by a few mm
    # before the next frames hold the distance.
    dmin = rt.config.collision_distance
    assert min(closest) > 0.5 * dmin
    assert all(dmin - 1e-3 <= c <= dmin + 5e-3 for c in closest[10:])  # pressed against the limit


def test_config_rejects_a_detection_distance_inside_the_collision_distance():
    with pytest.raises(ConfigError, match="collision_detection_distance=0.04"):
        RetargetConfig(collision_distance=0.05, collision_detection_distance=0.04)
    with pytest.raises(TypeError):
        RetargetConfig(max_iteration_step=0.3)  # type: ignore[call-arg]

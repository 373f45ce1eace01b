"""The constants module against the loaded model: names, counts, limits, groups, mirroring."""

import ast
import dataclasses
import pathlib

import mujoco
import numpy as np
import pytest

from top_core.errors import ConfigError, UnknownNameError
from top_core.model import HAND_SITES, RobotModel, build_spec
from top_core.robots import available_robots, get_robot


@pytest.fixture(scope="module")
def robot():
    return get_robot()


@pytest.fixture(scope="module")
def rm(robot):
    return RobotModel.build(robot)


def test_paper_joint_set(robot):
    assert robot.num_joints == 27
    assert len(robot.leg_joint_names) == 12
    assert len(robot.upper_joint_names) == 15
    assert robot.upper_joint_names[0] == "waist_yaw_joint"
    assert sum("left_" in n for n in robot.upper_joint_names) == 7
    assert sum("right_" in n for n in robot.upper_joint_names) == 7
    assert list(robot.leg_indices) == list(range(12))
    assert list(robot.upper_indices) == list(range(12, 27))


def test_locked_waist_joints_are_gone(rm, robot):
    names = [rm.model.joint(i).name for i in range(rm.model.njnt)]
    for locked in robot.locked_joints:
        assert locked not in names
    assert rm.model.nq == 7 + 27 and rm.model.nv == 6 + 27 and rm.model.nu == 27


def test_limits_match_model(rm, robot):
    m = rm.model
    for k, js in enumerate(robot.joints):
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, js.name)
        np.testing.assert_allclose(m.jnt_range[jid], [js.lower, js.upper], atol=1e-6, err_msg=js.name)
        # torque limits: the MJCF actuatorfrcrange (Unitree URDF effort limits)
        np.testing.assert_allclose(m.jnt_actfrcrange[jid], [-js.torque_limit, js.torque_limit], err_msg=js.name)
        np.testing.assert_allclose(m.actuator_ctrlrange[k], [-js.torque_limit, js.torque_limit])
        assert m.actuator_gainprm[k, 0] == 1.0 and m.actuator_biastype[k] == 0, "actuators must be plain torque motors"
        assert js.lower <= js.default_position <= js.upper, js.name
        assert js.kp > 0 and js.kd > 0 and js.hold_kp >= js.kp and js.velocity_limit > 0


def test_sites_bodies_and_sensors(rm):
    assert (rm.hand_sites >= 0).all() and rm.floor_geom >= 0
    assert len(rm.foot_geoms) == 8
    assert rm.imu_gyro_adr >= 0 and rm.imu_acc_adr >= 0


def test_default_stance_touches_the_floor(rm):
    d = mujoco.MjData(rm.model)
    d.qpos[:] = rm.default_qpos()
    mujoco.mj_forward(rm.model, d)
    lowest = min(d.geom_xpos[g][2] - rm.model.geom_size[g][0] for g in rm.foot_geoms)
    assert abs(lowest) < 1e-9
    assert 0.7 < d.qpos[2] < 0.85


def test_unknown_names_list_the_valid_ones(robot):
    with pytest.raises(UnknownNameError, match="left_knee_joint"):
        robot.joint_index("left_knee")
    with pytest.raises(UnknownNameError, match="unitree_g1"):
        get_robot("h1")
    assert available_robots() == ["unitree_g1"]


def test_payload_adds_mass_at_the_hands(robot, rm):
    import mujoco

    heavy = build_spec(robot, payload_kg=1.5).compile()
    assert heavy.body_mass.sum() == pytest.approx(rm.model.body_mass.sum() + 3.0)
    # each payload's centre of mass is the palm site, whatever the arm's pose
    data = mujoco.MjData(heavy)
    data.qpos[7:] = np.random.default_rng(1).uniform(-0.5, 0.5, heavy.nq - 7)
    mujoco.mj_kinematics(heavy, data)
    for side in HAND_SITES:
        np.testing.assert_allclose(
            data.xipos[heavy.body(f"{side}_payload").id], data.site_xpos[heavy.site(side).id], atol=1e-9
        )


# Files under ros_ws/src that may spell joint names, with the reason. The robot constants module
# is the one home of the names; every other file derives them from the RobotDescription.
JOINT_NAME_HOMES = {
    "top_core/top_core/robots/g1.py": "the G1 constants module",
}


def _joint_name_literals(path: pathlib.Path, names: set[str]) -> list[tuple[int, str]]:
    """(line, name) of every string literal in ``path`` that is exactly a joint name."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    return sorted(
        (node.lineno, node.value)
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in names
    )


def _robot_joint_names() -> set[str]:
    """Every joint name of every robot, the joints removed from the model included."""
    names: set[str] = set()
    for name in available_robots():
        robot = get_robot(name)
        names.update(robot.joint_names, robot.locked_joints)
    return names


def test_no_file_spells_a_joint_name(root):
    """Only the robot module spells out joint names (a string literal equal to one fails)."""
    src = pathlib.Path(root, "ros_ws", "src")
    names = _robot_joint_names()
    offenders = []
    for path in sorted(src.rglob("*.py")):
        rel = path.relative_to(src).as_posix()
        if rel in JOINT_NAME_HOMES:
            continue
        offenders += [f"{rel}:{line}: {name!r}" for line, name in _joint_name_literals(path, names)]
    assert not offenders, (
        "joint names spelled outside the robot module (derive them from get_robot(): "
        "joint_names, leg_joint_names, upper_joint_names, mirror, plot_joints):\n" + "\n".join(offenders)
    )


def test_the_joint_name_scan_sees_literals_and_its_exemptions_exist(root, tmp_path):
    names = _robot_joint_names()
    probe = tmp_path / "probe.py"
    probe.write_text('X = 1\nJOINT = "left_knee_joint"\nTEXT = f"{X}_knee_joint"  # derived, not spelled\n')
    assert _joint_name_literals(probe, names) == [(2, "left_knee_joint")]
    for rel in JOINT_NAME_HOMES:
        assert pathlib.Path(root, "ros_ws", "src", rel).is_file(), f"JOINT_NAME_HOMES lists a missing file {rel}"


def test_mirror_map_matches_the_model(robot, rm):
    """The mirror image of a pose puts every body at the mirror image (y -> -y) of its partner."""
    m = rm.model
    d = mujoco.MjData(m)

    def partner(name: str) -> str:
        for a, b in (("left_", "right_"), ("right_", "left_")):
            if name.startswith(a):
                return b + name.removeprefix(a)
        return name

    def body_positions(q):
        d.qpos[:] = rm.default_qpos()
        d.qpos[rm.qpos_idx] = q
        mujoco.mj_kinematics(m, d)
        return d.xpos.copy()

    bodies = [m.body(b).name for b in range(1, m.nbody)]
    images = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, partner(b)) for b in bodies]
    assert min(images) > 0, "every body has a mirror-image body"
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(-0.6, 0.6, robot.num_joints)
        q_image = np.empty_like(q)
        for i, name in enumerate(robot.joint_names):
            image, sign = robot.mirror_of(name)
            q_image[robot.joint_index(image)] = sign * q[i]
        x, x_image = body_positions(q), body_positions(q_image)
        for b, bi in zip(range(1, m.nbody), images, strict=True):
            np.testing.assert_allclose(x_image[bi], x[b] * [1.0, -1.0, 1.0], atol=1e-4, err_msg=m.body(b).name)


def test_description_rejects_a_bad_mirror_map_or_plot_joint(robot):
    mirror = dict(robot.mirror)
    left, (right, sign) = next((k, v) for k, v in mirror.items() if v[0] != k)
    with pytest.raises(ConfigError, match="symmetric"):
        dataclasses.replace(robot, mirror={**mirror, left: (right, -sign)})
    with pytest.raises(ConfigError, match="missing"):
        dataclasses.replace(robot, mirror={k: v for k, v in mirror.items() if k != left})
    with pytest.raises(UnknownNameError, match="plot joint"):
        dataclasses.replace(robot, plot_joints=robot.leg_joint_names[:1])
    with pytest.raises(UnknownNameError, match="left_knee_joint"):
        robot.mirror_of("left_knee")

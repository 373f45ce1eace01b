from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pytest

from top_core.config import check_range, from_dict, to_dict
from top_core.errors import ConfigError
from top_core.pd import pd_torque
from top_core.rotations import (
    IDENTITY_6D,
    matrix_to_6d,
    projected_gravity,
    quat_wxyz_to_matrix,
    sixd_to_matrix,
    tilt_angle,
    wxyz_to_xyzw,
    xyzw_to_wxyz,
)


def test_6d_round_trip_and_gram_schmidt():
    rng = np.random.default_rng(0)
    q = rng.normal(size=4)
    r = quat_wxyz_to_matrix(q)
    np.testing.assert_allclose(sixd_to_matrix(matrix_to_6d(r)), r, atol=1e-12)
    # a perturbed 6D vector still maps to a rotation
    r2 = sixd_to_matrix(matrix_to_6d(r) + 0.1)
    np.testing.assert_allclose(r2 @ r2.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r2) == pytest.approx(1.0)
    np.testing.assert_allclose(sixd_to_matrix(IDENTITY_6D), np.eye(3))


def test_projected_gravity_and_tilt():
    np.testing.assert_allclose(projected_gravity([1, 0, 0, 0]), [0, 0, -1])
    a = 0.3  # pitch forward about y
    q = [np.cos(a / 2), 0, np.sin(a / 2), 0]
    g = projected_gravity(q)
    assert g[0] == pytest.approx(np.sin(a)) and g[2] == pytest.approx(-np.cos(a))
    assert tilt_angle(q) == pytest.approx(a)
    np.testing.assert_allclose(xyzw_to_wxyz(wxyz_to_xyzw(np.array(q))), q)


def test_pd_clamps_to_torque_limit():
    tau = pd_torque(
        np.zeros(3),
        np.zeros(3),
        np.array([0.1, 1.0, -1.0]),
        np.zeros(3),
        np.full(3, 100.0),
        np.full(3, 2.0),
        np.array([0.0, 0.0, -5.0]),
        np.full(3, 25.0),
    )
    np.testing.assert_allclose(tau, [10.0, 25.0, -25.0])


@dataclass(frozen=True)
class Inner:
    gain: float = 1.0


@dataclass(frozen=True)
class Outer:
    name: str = "x"
    mode: Literal["a", "b"] = "a"
    inner: Inner = field(default_factory=Inner)
    pair: tuple[float, float] = (0.0, 1.0)


def test_config_rejects_unknown_keys_and_names_valid_ones():
    with pytest.raises(ConfigError, match=r"unknown key\(s\) \['gian'\].*gain"):
        from_dict(Outer, {"inner": {"gian": 2}})
    with pytest.raises(ConfigError, match="not one of"):
        from_dict(Outer, {"mode": "c"})
    with pytest.raises(ConfigError, match="expected a number"):
        from_dict(Outer, {"inner": {"gain": "fast"}})
    cfg = from_dict(Outer, {"inner": {"gain": 3}, "pair": [1, 2]})
    assert cfg.inner.gain == 3.0 and cfg.pair == (1.0, 2.0)
    assert from_dict(Outer, to_dict(cfg)) == cfg


def test_check_range_fails_on_nan():
    with pytest.raises(ConfigError):
        check_range("x", float("nan"), 0.0, 1.0)
    check_range("x", 0.5, 0.0, 1.0)


def test_servo_actuators_evaluate_the_same_pd_law():
    import mujoco

    from top_core.model import RobotModel
    from top_core.pd import servo_ctrl
    from top_core.robots import get_robot

    robot = get_robot()
    torque = RobotModel.build(robot, actuation="torque")
    servo = RobotModel.build(robot, actuation="servo")
    rng = np.random.default_rng(1)
    d = mujoco.MjData(servo.model)
    d.qpos[:] = servo.default_qpos()
    d.qpos[servo.qpos_idx] += rng.normal(0, 0.05, 27)
    d.qvel[servo.dof_idx] = rng.normal(0, 0.5, 27)
    q_des = robot.default_positions + rng.normal(0, 0.2, 27)
    dq_des = rng.normal(0, 1.0, 27)
    ff = rng.normal(0, 2.0, 27)
    d.ctrl[:] = servo_ctrl(q_des, dq_des, robot.kp, robot.kd, ff)
    mujoco.mj_forward(servo.model, d)
    q, dq = d.qpos[servo.qpos_idx], d.qvel[servo.dof_idx]
    expected = pd_torque(q, dq, q_des, dq_des, robot.kp, robot.kd, ff, robot.torque_limits)
    np.testing.assert_allclose(d.actuator_force, expected, atol=1e-9)
    assert torque.model.nu == servo.model.nu

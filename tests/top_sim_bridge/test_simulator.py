"""The simulated robot without ROS: standing, safety, faults, stability, the paper's premise."""

import numpy as np
import pytest

from top_core.errors import ConfigError, InvalidInputError
from top_sim_bridge.config import SimConfig
from top_sim_bridge.simulator import (
    WATCHDOG_DAMPING,
    WATCHDOG_HOLD,
    WATCHDOG_OK,
    WATCHDOG_RECOVERING,
    Simulator,
)


def run(sim, seconds, each=None):
    for _ in range(int(round(seconds / sim.config.control_period))):
        if each:
            each(sim)
        sim.step_control_period()


def test_hold_controller_stands_60s():
    sim = Simulator(SimConfig(controller="hold"))
    run(sim, 60.0)
    assert not sim.fallen and not sim.fault
    assert abs(sim.data.qpos[2] - sim.robot.default_base_height) < 0.03
    assert sim.mujoco_warnings() == 0


def test_standing_zmp_inside_polygon_near_com():
    sim = Simulator(SimConfig(controller="hold"))
    run(sim, 3.0)
    m = sim.stability()
    assert m.zmp_valid and m.zmp_inside and m.zml_distance > 0.03
    assert np.linalg.norm(m.zmp[:2] - m.com_projection[:2]) < 0.02  # quasi-static: ZMP under the CoM
    total = m.left_force[2] + m.right_force[2]
    assert total == pytest.approx(sim.model.body_mass.sum() * 9.81, rel=0.02)
    assert m.left_contacts == 4 and m.right_contacts == 4 and len(m.support_polygon) >= 4


def shoulder_swing(freq, amp=1.5, seconds=12.0):
    sim = Simulator()
    names = [n for n in sim.robot.upper_joint_names if "shoulder_pitch" in n]
    q0 = sim.robot.default_positions[sim.robot.indices_of(names)]

    def cmd(s):
        w = 2 * np.pi * freq
        q = q0 - amp * 0.5 * (1 - np.cos(w * s.time))
        dq = np.full(2, -amp * 0.5 * w * np.sin(w * s.time))
        assert s.set_command(names, q, dq).accepted

    for _ in range(int(seconds / 0.02)):
        cmd(sim)
        sim.step_control_period()
        if sim.fallen:
            break
    return sim


def test_the_papers_premise_fast_arms_topple_a_stiff_stance():
    slow = shoulder_swing(0.25)
    assert not slow.fallen, "a slow 1.5 rad two-arm swing must be survivable"
    fast = shoulder_swing(1.0)
    assert fast.fallen and fast.time < 6.0, "the same swing at 1 Hz must topple the PD stance"


@pytest.mark.parametrize(
    "kwargs,reason",
    [
        ({"names": ["left_knee_joint"], "position": [float("nan")]}, "non_finite"),
        ({"names": ["left_knee_joint"], "position": [0.3], "velocity": [float("inf")]}, "non_finite"),
        ({"names": ["left_knee"], "position": [0.3]}, "unknown_joint"),
        ({"names": ["left_knee_joint"], "position": [0.3, 0.1]}, "length_mismatch"),
        ({"names": ["left_knee_joint"], "position": [0.3], "kp": [1.0, 2.0]}, "length_mismatch"),
        ({"names": ["left_knee_joint", "left_knee_joint"], "position": [0.3, 0.3]}, "length_mismatch"),
        ({"names": ["left_knee_joint"], "position": [0.3], "kp": [-1.0]}, "out_of_range"),
    ],
)
def test_bad_commands_are_rejected_and_counted(kwargs, reason):
    sim = Simulator()
    before = sim.data.qpos.copy()
    res = sim.set_command(**kwargs)
    assert not res.accepted and res.reason == reason and res.detail
    assert sim.counters[reason] == 1
    # nothing reached the physics: the joint is still on the hold law, never commanded
    assert not np.isfinite(sim._cmd_time).any()
    np.testing.assert_array_equal(sim.data.qpos, before)


def test_unknown_joint_error_lists_valid_names():
    res = Simulator().set_command(["elbow"], [0.0])
    assert "left_elbow_joint" in res.detail


def test_targets_are_clamped_to_joint_limits():
    sim = Simulator()
    res = sim.set_command(["left_knee_joint"], [10.0])
    assert res.accepted and res.clamped == 1 and sim.counters["clamped"] == 1
    assert sim._cmd_q[sim.robot.joint_index("left_knee_joint")] == pytest.approx(sim.robot.upper_limits[3])


def test_torques_are_clamped_to_torque_limits():
    sim = Simulator()
    all_names = list(sim.robot.joint_names)
    far = np.where(sim.robot.default_positions > 0, sim.robot.lower_limits, sim.robot.upper_limits)
    sim.set_command(all_names, far, kp=np.full(27, 1e4), kd=np.zeros(27))
    sim.step_control_period()
    tau = sim.state().tau
    assert np.all(np.abs(tau) <= sim.robot.torque_limits + 1e-9)
    assert np.sum(np.isclose(np.abs(tau), sim.robot.torque_limits)) >= 20


@pytest.mark.parametrize("stale_mode,expected", [("damping", WATCHDOG_DAMPING), ("hold", WATCHDOG_HOLD)])
def test_watchdog_entry_and_recovery(stale_mode, expected):
    sim = Simulator(SimConfig(stale_mode=stale_mode, watchdog_timeout=0.1, recovery_time=0.2))
    names = list(sim.robot.joint_names)
    sim.set_command(names, sim.robot.default_positions)
    run(sim, 0.06)
    assert sim.watchdog_state() == WATCHDOG_OK
    run(sim, 0.1)  # 0.16 s without a command
    assert sim.watchdog_state() == expected
    if stale_mode == "damping":
        # kp = 0: the torque only opposes velocity
        sim._update_fall()
        tau = sim._torques()
        dq = sim.data.qvel[sim.robot_model.dof_idx]
        np.testing.assert_allclose(
            tau, np.clip(-sim.config.damping_kd * dq, -sim.robot.torque_limits, sim.robot.torque_limits)
        )
    sim.set_command(names, sim.robot.default_positions)
    assert sim.watchdog_state() == WATCHDOG_RECOVERING
    # mid-ramp torque lies between the safe law and the command law
    run(sim, 0.06, each=lambda s: s.set_command(names, s.robot.default_positions))
    assert sim.watchdog_state() == WATCHDOG_RECOVERING
    run(sim, 0.2, each=lambda s: s.set_command(names, s.robot.default_positions))
    assert sim.watchdog_state() == WATCHDOG_OK


def test_fall_detection_and_reset():
    sim = Simulator(SimConfig(stale_mode="damping", watchdog_timeout=0.02))
    sim.set_command(list(sim.robot.joint_names), sim.robot.default_positions, kp=np.zeros(27), kd=np.zeros(27))
    run(sim, 4.0)
    assert sim.fallen and sim.fall_reason in ("base_height", "base_tilt", "body_contact")
    ep = sim.episode_id
    assert sim.reset() == ep + 1
    assert not sim.fallen and sim.time == 0.0
    np.testing.assert_allclose(sim.state().q, sim.robot.default_positions)


def test_push_topples_and_bad_push_is_refused():
    sim = Simulator(SimConfig(controller="hold"))
    run(sim, 0.5)
    with pytest.raises(InvalidInputError):
        sim.push((float("nan"), 0, 0))
    sim.push(force=(400.0, 0.0, 0.0), duration=0.5)
    run(sim, 3.0)
    assert sim.fallen


def test_non_finite_state_is_a_fault_not_a_reset():
    sim = Simulator(SimConfig(controller="hold"))
    sim.data.qvel[7] = np.nan
    sim.step_control_period()
    assert sim.fault and "non-finite" in sim.fault_reason
    t = sim.time
    sim.step_control_period()
    assert sim.time == t  # stays stopped until reset
    sim.reset(clear_fault=True)
    assert not sim.fault


def test_same_inputs_same_trajectory_bit_for_bit():
    hashes = []
    for _ in range(2):
        sim = Simulator()
        names = list(sim.robot.upper_joint_names)
        run(
            sim,
            1.0,
            each=lambda s, names=names: s.set_command(names, s.robot.default_positions[12:] + 0.2 * np.sin(s.time)),
        )
        hashes.append(sim.state_hash())
    assert hashes[0] == hashes[1]


def test_config_validation():
    with pytest.raises(ConfigError, match="whole number"):
        SimConfig(control_period=0.021)
    with pytest.raises(ConfigError):
        SimConfig(timestep=float("nan"))

"""top_core.lean: the payload it reads off the arms' torques, the lean it makes, its guards."""

import numpy as np
import pytest

from top_core.errors import ConfigError
from top_core.lean import LeanConfig, StanceLean
from top_core.robots import get_robot
from top_sim_bridge.config import SimConfig
from top_sim_bridge.simulator import Simulator

ROBOT = get_robot()
PERIOD = 0.02


def settled_state(payload_kg: float, upper_q: np.ndarray | None = None):
    """The simulator's state holding the stance (stiff hold gains) with ``payload_kg`` at each
    palm, the arms moved to ``upper_q`` over 1 s and held there 1 s."""
    sim = Simulator(SimConfig(payload_kg=payload_kg))
    sim.reset()
    q0 = ROBOT.default_positions.copy()
    q1 = q0.copy()
    if upper_q is not None:
        q1[ROBOT.upper_indices] = upper_q
    kp, kd = ROBOT.gains("hold")
    ticks = int(1.0 / PERIOD)
    for k in range(2 * ticks):
        a = min(k / ticks, 1.0)
        sim.set_command(list(ROBOT.joint_names), (1 - a) * q0 + a * q1, np.zeros(27), kp=kp, kd=kd)
        sim.step_control_period()
    assert not sim.fallen
    return sim.state()


def reach_forward() -> np.ndarray:
    """Both forearms held forward (shoulder pitch 0, elbow 1.5 rad): the hands ahead of the feet."""
    q = ROBOT.default_positions[ROBOT.upper_indices].copy()
    names = list(ROBOT.upper_joint_names)
    for side in ("left", "right"):
        q[names.index(f"{side}_shoulder_pitch_joint")] = 0.0
        q[names.index(f"{side}_elbow_joint")] = 1.5
    return q


@pytest.mark.parametrize("kg", [0.0, 1.0, 3.0])
def test_the_payload_is_read_off_the_arms_torques(kg):
    st = settled_state(kg, reach_forward())
    est = StanceLean(ROBOT, PERIOD).estimate_payload(st.q, st.tau, st.base_quat)
    assert est == pytest.approx([kg, kg], abs=0.15)


def static_torques(lean: StanceLean, upper_q: np.ndarray, kg: float) -> tuple[np.ndarray, np.ndarray]:
    """(q, tau) of the stance with ``upper_q`` holding ``kg`` at each palm, at rest and upright:
    the model's own static torques, what the motors report once the arms have settled."""
    q = ROBOT.default_positions.copy()
    q[ROBOT.upper_indices] = upper_q
    qp = lean.model.measured_configuration(q)
    jz = lean.model.palm_jacobians_z(qp)
    return q, lean.model.gravity_torques(qp) + kg * 9.81 * jz.sum(axis=0)


def test_a_payload_ahead_of_the_feet_leans_the_body_back_by_the_static_com():
    names = list(ROBOT.upper_joint_names)
    up = ROBOT.default_positions[ROBOT.upper_indices].copy()
    for side in ("left", "right"):  # arms reaching forward and down, as set M's reach clips do
        up[names.index(f"{side}_shoulder_pitch_joint")] = -0.3
        up[names.index(f"{side}_elbow_joint")] = 1.2
    upright = np.array([1.0, 0.0, 0.0, 0.0])
    leans = {}
    for kg in (0.0, 3.0):
        lean = StanceLean(ROBOT, PERIOD)
        q, tau = static_torques(lean, up, kg)
        for _ in range(150):  # 3 s at rest: both low-passes converge
            offsets = lean.update(q, np.zeros(27), tau, upright)
        assert lean.payload_kg == pytest.approx([kg, kg], abs=1e-3)
        c = lean.static_com(up, lean.payload_kg)
        centre = lean.model.support_polygon.mean(axis=0)
        expected = (c[0] - centre[0]) / (c[2] - lean.model.sole_height)
        assert lean.lean == pytest.approx(expected, rel=1e-3)
        # the lean goes onto both ankle pitch targets, nothing else
        legs = [ROBOT.joint_names[i] for i in ROBOT.leg_indices]
        pitch = [legs.index("left_ankle_pitch_joint"), legs.index("right_ankle_pitch_joint")]
        assert offsets[pitch] == pytest.approx([expected, expected], rel=1e-3)
        assert np.count_nonzero(offsets) == 2
        leans[kg] = lean.lean
    # 3 kg a hand puts the CoM about 5 cm ahead of the feet's middle: a lean of several degrees
    # back, where the empty-handed reach needs a third of it
    assert leans[3.0] > 0.06 and 0.0 < leans[0.0] < leans[3.0] / 2


def test_the_lean_is_clipped_and_non_finite_input_changes_nothing():
    lean = StanceLean(ROBOT, PERIOD, LeanConfig(max_lean=0.005, lean_time_constant=0.0, payload_time_constant=0.0))
    st = settled_state(3.0, reach_forward())
    before = lean.update(st.q, np.zeros(27), st.tau, st.base_quat).copy()
    assert lean.payload_kg == pytest.approx([3.0, 3.0], abs=0.15)
    assert np.max(before) == pytest.approx(0.005)  # the static CoM asks for 0.008 rad
    for bad in ("q", "dq", "tau", "quat"):
        args = {"q": st.q.copy(), "dq": np.zeros(27), "tau": st.tau.copy(), "quat": st.base_quat.copy()}
        args[bad][0] = np.nan
        out = lean.update(args["q"], args["dq"], args["tau"], args["quat"])
        assert np.array_equal(out, before), bad
    assert np.array_equal(lean.update(st.q, np.zeros(27), st.tau, np.zeros(4)), before)
    lean.reset()
    assert lean.lean == 0.0 and not lean.payload_kg.any() and not lean.offsets.any()


@pytest.mark.parametrize(
    "field,value",
    [
        ("max_lean", 0.5),
        ("max_lean", float("nan")),
        ("lean_time_constant", -1.0),
        ("max_payload_kg", 50.0),
    ],
)
def test_lean_config_refuses_values_out_of_range(field, value):
    with pytest.raises(ConfigError, match=field):
        LeanConfig(**{field: value})

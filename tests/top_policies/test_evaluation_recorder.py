"""EpisodeRecorder: the log both evaluators build, with the fixed-root reference beside the robot."""

import numpy as np

from top_core.robots import get_robot
from top_policies.evaluation.recorder import SETTLE_TICKS, EpisodeRecorder
from top_sim_bridge.config import SimConfig
from top_sim_bridge.simulator import Simulator

ROBOT = get_robot()


def _tick(rec, sim, t, target):
    d, rm = sim.data, sim.robot_model
    st = sim.state()
    rec.record(
        t,
        st.q,
        target,
        np.zeros(12),
        d.site_xpos[rm.hand_sites].copy(),
        d.site_xmat[rm.hand_sites].reshape(2, 3, 3).copy(),
        st.base_quat,
        0.05,
        True,
        0.01,
    )


def test_a_standing_robot_at_its_target_has_its_reference_hands_where_its_own_are():
    sim = Simulator(SimConfig())
    sim.reset()
    rec = EpisodeRecorder(ROBOT, "M/x/test-0000", 101, 0.02, lambda: sim.robot_model.default_qpos()[0:3])
    target = ROBOT.default_positions[ROBOT.upper_indices].copy()
    _tick(rec, sim, 0.02, target)
    log = rec.log
    assert log.source_duration == 1.0 and log.control_period == 0.02 and len(log.t) == 1
    # the robot at its default pose where it starts: the pinned twin's hands coincide with its own
    np.testing.assert_allclose(log.ref_hand_pos[0], log.hand_pos[0], atol=2e-3)
    np.testing.assert_allclose(log.gravity_xy[0], [0.0, 0.0], atol=1e-6)
    # a target with the arms raised moves the reference hands, not the measured ones
    raised = target.copy()
    raised[ROBOT.upper_joint_names.index("left_shoulder_pitch_joint")] = -1.5
    _tick(rec, sim, 0.04, raised)
    assert np.linalg.norm(log.ref_hand_pos[1][0] - log.hand_pos[1][0]) > 0.2
    np.testing.assert_allclose(log.ref_hand_pos[1][1], log.hand_pos[1][1], atol=2e-3)


def test_an_episode_completes_only_after_settling_past_the_last_frame():
    sim = Simulator(SimConfig())
    sim.reset()
    rec = EpisodeRecorder(ROBOT, "M/x/test-0000", 11, 0.02, np.zeros(3))
    done = [rec.motion_complete(1.0 + 0.02 * i) for i in range(SETTLE_TICKS)]
    assert done == [False] * (SETTLE_TICKS - 1) + [True]
    assert rec.log.complete_at == 1.0 and rec.log.completed and rec.log.fell_at is None
    rec2 = EpisodeRecorder(ROBOT, "M/x/test-0001", 11, 0.02, np.zeros(3))
    rec2.motion_complete(1.0)
    rec2.fell(1.1)
    assert rec2.log.fell_at == 1.1 and not rec2.log.completed

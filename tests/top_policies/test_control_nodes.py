"""time_optimizer, upper_body_tracker and lower_body_policy nodes in-process: one target per
state tick, playhead speed, holds, rejected bad input, start-up refusal on bad metadata."""

import json
import math
import pathlib
import shutil
import time

import pytest
import rclpy
from geometry_msgs.msg import Quaternion
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Header

from tests.conftest import ROOT
from top_core.errors import ModelMetadataError
from top_core.robots import get_robot
from top_msgs.msg import JointCommand, MotionFrame, MotionTarget
from top_ros import qos
from top_ros.conversions import seconds_to_stamp

ROBOT = get_robot()


class Harness:
    def __init__(self, ctx, *nodes):
        self.ctx = ctx
        self.io = rclpy.create_node("harness", context=ctx)
        self.ex = SingleThreadedExecutor(context=ctx)
        for n in (self.io, *nodes):
            self.ex.add_node(n)
        self.nodes = nodes

    def spin_until(self, pred, timeout=20.0, what="condition"):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.ex.spin_once(timeout_sec=0.01)
            if pred():
                return
        raise AssertionError(f"timed out waiting for {what}")

    def close(self):
        for n in (*self.nodes, self.io):
            n.destroy_node()


def frames(n=11, source="clip/0", nan_at=None):
    out = []
    for k in range(n):
        pos = [0.0] * 15
        pos[3] = 0.01 * k  # left elbow moves at 1 rad/s of source time
        if k == nan_at:
            pos[3] = math.nan
        out.append(
            MotionFrame(
                source_id=source,
                frame_index=k,
                source_time=0.01 * k,
                joint_names=list(ROBOT.upper_joint_names),
                position=pos,
                velocity=[0.0] * 3 + [1.0] + [0.0] * 11,
                base_orientation_6d=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
                last_frame=k == n - 1,
            )
        )
    return out


def time_optimizer_io(ctx, **params):
    """A time optimizer on /reference/motion with the given parameters, and the harness's
    target list, reference and state publishers, matched."""
    from top_policies.time_optimizer_node import TimeOptimizer

    node = TimeOptimizer(
        context=ctx,
        parameter_overrides=[Parameter("use_latent", value=False)] + [Parameter(k, value=v) for k, v in params.items()],
    )
    h = Harness(ctx, node)
    targets = []
    h.io.create_subscription(MotionTarget, "/top/target", targets.append, qos.CONTROL)
    ref = h.io.create_publisher(MotionFrame, "/reference/motion", qos.REFERENCE)
    js = h.io.create_publisher(JointState, "/joint_states", qos.CONTROL)
    h.spin_until(lambda: ref.get_subscription_count() and js.get_subscription_count(), what="matching")
    return node, h, targets, ref, js


def joint_state(t):
    return JointState(
        header=Header(stamp=seconds_to_stamp(t)),
        name=list(ROBOT.joint_names),
        position=ROBOT.default_positions.tolist(),
        velocity=[0.0] * 27,
    )


def test_time_optimizer_answers_each_tick_once_and_holds_at_the_end(ctx):
    node, h, targets, ref, js = time_optimizer_io(ctx, fixed_dt=0.02)
    try:
        for f in frames(nan_at=None):
            ref.publish(f)
        bad = frames(n=1, source="bad")[0]
        bad.position = bad.position[:5]
        ref.publish(bad)
        h.spin_until(lambda: node.messages_in == 11 and node.messages_rejected == 1, what="frames buffered")
        answers = []
        for i in range(15):
            js.publish(joint_state(0.02 * i))
            js.publish(joint_state(0.02 * i))  # a repeated stamp is not a new tick: the same answer again
            h.spin_until(lambda i=i: len(answers) + len(targets) == 2 * (i + 1), what=f"target {i}")
            answers.append(targets.pop())
            assert answers[-1] == targets[-1], "the repeat must be answered with the identical target"
        assert len(targets) == 15 and all(a == b for a, b in zip(answers, targets, strict=True))
        heads = [t.playhead for t in targets]
        assert heads[:3] == pytest.approx([0.0, 0.01, 0.02])  # dt 0.02: half speed
        assert targets[1].slow_factor == pytest.approx(2.0) and targets[1].velocity[3] == pytest.approx(0.5)
        assert targets[-1].motion_complete and targets[-1].hold_reason == "end_of_motion"
        assert targets[-1].position[3] == pytest.approx(0.1)
        assert [t.header.stamp.nanosec for t in targets[:3]] == [0, 20_000_000, 40_000_000]
    finally:
        h.close()


def test_upper_body_tracker_turns_targets_into_upper_commands(ctx):
    from top_policies.upper_body_tracker_node import UpperBodyTracker

    node = UpperBodyTracker(context=ctx)
    h = Harness(ctx, node)
    try:
        cmds = []
        h.io.create_subscription(JointCommand, "/joint_command", cmds.append, qos.CONTROL)
        pub = h.io.create_publisher(MotionTarget, "/top/target", qos.CONTROL)
        h.spin_until(lambda: pub.get_subscription_count(), what="matching")
        names = list(reversed(ROBOT.upper_joint_names))  # any order, by name
        pub.publish(
            MotionTarget(
                header=Header(stamp=seconds_to_stamp(0.04)),
                joint_names=names,
                position=[float(i) * 0.01 for i in range(15)],
                velocity=[0.0] * 15,
            )
        )
        pub.publish(MotionTarget(joint_names=names, position=[math.nan] * 15, velocity=[0.0] * 15))
        h.spin_until(lambda: cmds and node.messages_rejected == 1, what="command and rejection")
        c = cmds[0]
        assert list(c.joint_names) == list(ROBOT.upper_joint_names)
        assert c.position[0] == pytest.approx(0.14)  # waist yaw was last in the reversed list
        assert c.header.stamp.nanosec == 40_000_000 and len(c.kp) == 15
        assert len(cmds) == 1
    finally:
        h.close()


def imu(t):
    return Imu(header=Header(stamp=seconds_to_stamp(t)), orientation=Quaternion(w=1.0, x=0.0, y=0.0, z=0.0))


def stance_target(t):
    """A /top/target at the upper body's default pose, stamped t."""
    return MotionTarget(
        header=Header(stamp=seconds_to_stamp(t)),
        joint_names=list(ROBOT.upper_joint_names),
        position=ROBOT.default_positions[12:].tolist(),
        velocity=[0.0] * 15,
        base_orientation_6d=[1.0, 0, 0, 0, 1.0, 0],
    )


def lower_body_io(h):
    """The harness's leg-command list and a ``tick(state, t[, target])`` that publishes a tick's
    three inputs (the state, /imu and /top/target stamped t, the stance target unless one is
    given) to a lower-body node, matched."""
    cmds = []
    h.io.create_subscription(JointCommand, "/joint_command", cmds.append, qos.CONTROL)
    js = h.io.create_publisher(JointState, "/joint_states", qos.CONTROL)
    ip = h.io.create_publisher(Imu, "/imu", qos.CONTROL)
    tp = h.io.create_publisher(MotionTarget, "/top/target", qos.CONTROL)
    h.spin_until(
        lambda: js.get_subscription_count() and ip.get_subscription_count() and tp.get_subscription_count(),
        what="matching",
    )

    def tick(state, t, target=None):
        js.publish(state)
        ip.publish(imu(t))
        tp.publish(stance_target(t) if target is None else target)

    return cmds, tick


def test_lower_body_policy_commands_legs_and_holds_on_bad_input(ctx, tiny_lower_policy):
    from top_policies.lower_body_policy_node import LowerBodyPolicy

    node = LowerBodyPolicy(context=ctx, parameter_overrides=[Parameter("model_dir", value=tiny_lower_policy)])
    h = Harness(ctx, node)
    try:
        cmds, tick = lower_body_io(h)
        for i in range(3):
            tick(joint_state(0.02 * i), 0.02 * i)
            h.spin_until(lambda i=i: len(cmds) == i + 1, what=f"leg command {i}")
        assert list(cmds[0].joint_names) == list(ROBOT.leg_joint_names)
        assert len(cmds[0].kp) == 0  # the policy in control: the robot module's default gains
        assert node.state == "running" and node.messages_in == 3
        bad = joint_state(0.06)
        bad.position[0] = math.nan
        tick(bad, 0.06)
        h.spin_until(lambda: len(cmds) == 4, what="hold command")
        assert cmds[-1].position == pytest.approx(ROBOT.default_positions[:12].tolist())
        # holding stands by PD alone: the stiff hold gains, not the policy's
        assert list(cmds[-1].kp) == pytest.approx(ROBOT.hold_kp[ROBOT.leg_indices].tolist())
        assert list(cmds[-1].kd) == pytest.approx(ROBOT.hold_kd[ROBOT.leg_indices].tolist())
        assert node.state.startswith("holding") and node.messages_rejected == 1
    finally:
        h.close()


def test_lower_body_policy_with_the_stance_lean_adds_it_to_both_ankle_pitches(ctx, tiny_lower_policy):
    """stance_lean: the policy's leg targets plus top_core.lean's offsets, computed from the state's
    efforts (here: the model's own static torques of the stance with 3 kg a hand); a state with no
    efforts is held, by name; the lean is refused under the stiff stance."""
    import numpy as np

    from top_core.errors import ConfigError
    from top_core.lean import StanceLean
    from top_policies.lower_body_policy_node import LowerBodyPolicy

    reference = StanceLean(ROBOT, 0.02)
    q = ROBOT.default_positions.copy()
    for side in ("left", "right"):  # both arms reaching forward and down
        q[ROBOT.joint_names.index(f"{side}_shoulder_pitch_joint")] = -0.3
        q[ROBOT.joint_names.index(f"{side}_elbow_joint")] = 1.2
    qp = reference.model.measured_configuration(q)
    jz = reference.model.palm_jacobians_z(qp)
    tau = reference.model.gravity_torques(qp) + 3.0 * 9.81 * jz.sum(axis=0)
    got: dict[bool, list] = {False: [], True: []}  # per run: (leg command, the lean's offsets)
    for lean in (False, True):  # one node at a time: an idle one would queue the other's inputs
        node = LowerBodyPolicy(
            context=ctx,
            parameter_overrides=[Parameter("model_dir", value=tiny_lower_policy), Parameter("stance_lean", value=lean)],
        )
        h = Harness(ctx, node)
        try:
            cmds, tick = lower_body_io(h)
            for i in range(3):
                state = joint_state(0.02 * i)
                state.position, state.effort = q.tolist(), tau.tolist()
                tick(state, 0.02 * i)
                h.spin_until(lambda i=i, c=cmds: len(c) == i + 1, what=f"leg command {i}")
                expected = reference.update(q, np.zeros(27), tau, [1.0, 0, 0, 0]).copy() if lean else 0
                got[lean].append((cmds[-1].position, expected))
            if lean:
                tick(joint_state(0.06), 0.06)  # no efforts: nothing to lean by
                h.spin_until(lambda c=cmds: len(c) == 4, what="hold command")
                assert "joint_states.effort" in node.state and node.messages_rejected == 1
        finally:
            h.close()
    names = [ROBOT.joint_names[i] for i in ROBOT.leg_indices]
    pitch = [names.index("left_ankle_pitch_joint"), names.index("right_ankle_pitch_joint")]
    for (plain, _), (leaned, offsets) in zip(got[False], got[True], strict=True):
        assert np.asarray(leaned) - np.asarray(plain) == pytest.approx(offsets, abs=1e-9)
        assert offsets[pitch[0]] > 0.0 and np.count_nonzero(offsets) == 2
    with pytest.raises(ConfigError, match="stance_lean: runs under controller 'policy' only"):
        LowerBodyPolicy(
            context=ctx,
            parameter_overrides=[Parameter("controller", value="stiff_stance"), Parameter("stance_lean", value=True)],
        )


def test_lower_body_policy_at_half_its_period_runs_the_policy_every_other_tick_and_holds_between(
    ctx, tiny_lower_policy
):
    from top_core.errors import ConfigError
    from top_policies.lower_body_policy_node import LowerBodyPolicy

    params = [Parameter("model_dir", value=tiny_lower_policy), Parameter("control_period", value=0.01)]
    node = LowerBodyPolicy(context=ctx, parameter_overrides=params + [Parameter("policy_period", value=0.02)])
    steps = []
    inner = node.controller.step
    node.controller.step = lambda *a: steps.append(a[0].copy()) or inner(*a)
    h = Harness(ctx, node)
    try:
        cmds, tick = lower_body_io(h)
        for i in range(4):
            state = joint_state(0.01 * i)
            state.position[0] += 0.01 * i  # a different state each tick
            tick(state, 0.01 * i)
            h.spin_until(lambda i=i: len(cmds) == i + 1, what=f"leg command {i}")
        assert len(steps) == 2 and steps[1][0] == pytest.approx(steps[0][0] + 0.02)  # ticks 0 and 2
        assert list(cmds[1].position) == list(cmds[0].position) and list(cmds[3].position) == list(cmds[2].position)
        assert [c.header.stamp.nanosec for c in cmds] == [0, 10_000_000, 20_000_000, 30_000_000]
    finally:
        h.close()
    with pytest.raises(ConfigError, match="not a whole multiple"):
        LowerBodyPolicy(context=ctx, parameter_overrides=params + [Parameter("policy_period", value=0.015)])


def test_lower_body_policy_refuses_a_policy_for_another_robot(ctx, tiny_lower_policy, tmp_path):
    from top_policies.lower_body_policy_node import LowerBodyPolicy

    bad = tmp_path / "bad"
    shutil.copytree(tiny_lower_policy, bad)
    meta = json.loads((bad / "policy.json").read_text())
    meta["robot"] = "unitree_h1"
    (bad / "policy.json").write_text(json.dumps(meta))
    with pytest.raises(ModelMetadataError, match="'robot' is 'unitree_h1'"):
        LowerBodyPolicy(context=ctx, parameter_overrides=[Parameter("model_dir", value=str(bad))])


def test_lower_body_stiff_stance_answers_every_tick_with_the_stance_at_hold_gains(ctx):
    from top_policies.lower_body_policy_node import LowerBodyPolicy

    node = LowerBodyPolicy(
        context=ctx,
        parameter_overrides=[
            Parameter("controller", value="stiff_stance"),
            Parameter("model_dir", value="/nonexistent"),
        ],
    )
    h = Harness(ctx, node)
    try:
        cmds = []
        h.io.create_subscription(JointCommand, "/joint_command", cmds.append, qos.CONTROL)
        js = h.io.create_publisher(JointState, "/joint_states", qos.CONTROL)
        h.spin_until(lambda: js.get_subscription_count(), what="matching")
        for i in range(3):  # no /imu and no /top/target: the stance needs neither
            js.publish(joint_state(0.02 * i))
            h.spin_until(lambda i=i: len(cmds) == i + 1, what=f"leg command {i}")
        assert [c.header.stamp.nanosec for c in cmds] == [0, 20_000_000, 40_000_000]
        for c in cmds:
            assert list(c.position) == pytest.approx(ROBOT.default_positions[ROBOT.leg_indices].tolist())
            assert list(c.kp) == pytest.approx(ROBOT.hold_kp[ROBOT.leg_indices].tolist())
        assert "stiff_stance" in node.state
    finally:
        h.close()


def test_time_optimizer_speed_limit_mode_slows_a_fast_reference(ctx):
    node, h, targets, ref, js = time_optimizer_io(ctx, mode="speed_limit", speed_limit=0.25, horizon=1)
    try:
        for f in frames():  # the elbow at 1 rad/s against a 0.25 rad/s limit: four times slower
            ref.publish(f)
        h.spin_until(lambda: node.messages_in == 11, what="frames buffered")
        for i in range(3):
            js.publish(joint_state(0.02 * i))
            h.spin_until(lambda i=i: len(targets) == i + 1, what=f"target {i}")
        assert targets[1].applied_dt == pytest.approx(0.04) and targets[1].mode == "speed_limit"
        assert targets[2].playhead == pytest.approx(0.01)  # 0.02 s ticks at dt 0.04: half a frame each
    finally:
        h.close()


def test_lower_body_policy_refuses_z_from_another_encoder(ctx):
    """The committed residual reads z of models/vae_mtr: a target whose z names that encoder is
    answered, one whose z names another is rejected with both encoders named, as TOP does."""
    from top_policies.lower_body_policy_node import LowerBodyPolicy

    model = pathlib.Path(ROOT) / "models" / "lower_body_residual"
    want = json.loads((model / "policy.json").read_text())["encoder_id"]
    node = LowerBodyPolicy(context=ctx, parameter_overrides=[Parameter("model_dir", value=str(model))])
    h = Harness(ctx, node)
    try:
        cmds, tick = lower_body_io(h)
        for i, encoder in enumerate((want, "0123456789abcdef")):
            target = stance_target(0.02 * i)
            target.z, target.encoder_id = [0.0] * 64, encoder
            tick(joint_state(0.02 * i), 0.02 * i, target)
            if encoder == want:
                h.spin_until(lambda: len(cmds) == 1, what="the command of the tick with the right z")
        h.spin_until(lambda: node.messages_rejected == 1, what="the rejection of the other encoder's z")
        assert "0123456789abcdef" in node.last_rejection and want in node.last_rejection
        assert "models/vae_mtr" in node.last_rejection
    finally:
        h.close()


def test_time_optimizer_forwards_the_encoder_of_each_clips_z(ctx):
    """Targets carry z and the id of the encoder that produced it (from /reference/clip), so the
    lower body can check the z it reads."""
    from top_msgs.msg import MotionClip
    from top_policies.time_optimizer_node import TimeOptimizer

    node = TimeOptimizer(context=ctx, parameter_overrides=[Parameter("fixed_dt", value=0.01)])
    h = Harness(ctx, node)
    try:
        targets = []
        h.io.create_subscription(MotionTarget, "/top/target", targets.append, qos.CONTROL)
        clips = h.io.create_publisher(MotionClip, "/reference/clip", qos.REFERENCE)
        js = h.io.create_publisher(JointState, "/joint_states", qos.CONTROL)
        h.spin_until(lambda: clips.get_subscription_count() and js.get_subscription_count(), what="matching")
        for k, f in enumerate(frames()):
            clips.publish(MotionClip(frame=f, z=[0.1 * k] * 64, encoder_id="feedc0de12345678", window_half=15))
        h.spin_until(lambda: node.messages_in == 11, what="clip frames buffered")
        for i in range(3):
            js.publish(joint_state(0.02 * i))
            h.spin_until(lambda i=i: len(targets) == i + 1, what=f"target {i}")
        assert all(t.encoder_id == "feedc0de12345678" and len(t.z) == 64 for t in targets)
        assert targets[2].z[0] == pytest.approx(0.4)  # original speed: two frames a tick, frame 4 at tick 2
    finally:
        h.close()

"""lower_body_policy: each tick, /joint_states + /imu + /top/target -> 12 leg commands.

Reads only what a real robot provides (never ground truth). A tick is a new /joint_states
stamp; the node waits for the /imu and /top/target of the same stamp (lockstep) and otherwise
uses the newest ones while they are fresh. Stale or non-finite inputs: it holds the default
leg pose and logs the reason.

``controller: stiff_stance`` is the no-learning baseline: every tick is answered at once with the
default leg pose at the robot module's stiff hold gains.

``stance_lean: true`` adds top_core.lean's ankle-pitch lean to the policy's leg targets every
control tick, from the state's positions, velocities and efforts and the matched IMU.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass

import numpy as np
from sensor_msgs.msg import Imu, JointState

from top_core.errors import ConfigError
from top_core.lean import StanceLean
from top_core.retiming import policy_decimation
from top_core.robots import get_robot
from top_core.ticks import TickSync
from top_msgs.msg import JointCommand, MotionTarget
from top_policies.lower_body.controller import LowerBodyController
from top_policies.lower_body.runtime import LowerBodyRuntime
from top_policies.model_metadata import z_encoder_mismatch
from top_ros import qos
from top_ros.conversions import finite_array, named_joint_array, stamp_to_ns
from top_ros.node import TopNode, run
from top_ros.params import declare, param

CONTROLLERS = ("policy", "stiff_stance")


@dataclass(frozen=True)
class LowerBodyParams:
    controller: str = param(
        "policy",
        "policy: the learned balance policy; stiff_stance: no learning, the legs held "
        "at the stance with the robot module's hold gains",
        choices=CONTROLLERS,
    )
    model_dir: str = param("models/lower_body", "folder with policy.onnx and policy.json (controller policy)")
    control_period: float = param(0.02, "control tick (s)", 0.002, 0.1)
    policy_period: float = param(
        0.0,
        "how often the policy runs (s; 0: every control tick); must match the policy's own period, "
        "a whole multiple of control_period (0.02 in a 0.01 s loop: its command held for two ticks)",
        0.0,
        0.1,
    )
    stale_timeout: float = param(0.1, "sim s after which /imu or /top/target is stale: hold", 0.0, 10.0)
    stance_lean: bool = param(
        False,
        "lean the stance about the ankles so that the static CoM, with the payload the arms' "
        "/joint_states efforts reveal, stays over the feet (top_core.lean; controller policy only)",
    )


class LowerBodyPolicy(TopNode):
    def __init__(self, **kwargs):
        super().__init__("lower_body_policy", **kwargs)
        p = self.params = declare(self, LowerBodyParams)
        self.robot = get_robot()
        self.controller = None
        policy_period = p.policy_period or p.control_period
        self.decimation = policy_decimation(policy_period, p.control_period)
        self._phase = 0  # healthy ticks since the policy last ran, modulo decimation
        self._last_legs: list[float] = []
        if p.controller == "policy":
            self.controller = LowerBodyController(LowerBodyRuntime(p.model_dir, self.robot, policy_period), self.robot)
        self.lean = None
        if p.stance_lean:
            if self.controller is None:
                raise ConfigError(
                    f"stance_lean: runs under controller 'policy' only (got {p.controller!r}): the "
                    "stiff stance answers from the state's stamp alone and has no IMU to lean by"
                )
            self.lean = StanceLean(self.robot, p.control_period)
        self.names = list(self.robot.joint_names)
        self.legs = list(self.robot.leg_joint_names)
        self.upper = list(self.robot.upper_joint_names)
        self.default_legs = self.robot.default_positions[self.robot.leg_indices].tolist()
        # holding uses the stiff hold gains of the robot module: the policy's own gains do not
        # stand by PD alone (a realtime graph can tick before every input has arrived)
        self.hold_kp = self.robot.hold_kp[self.robot.leg_indices].tolist()
        self.hold_kd = self.robot.hold_kd[self.robot.leg_indices].tolist()
        self.pub = self.create_publisher(JointCommand, "/joint_command", qos.CONTROL_OUT)
        self.create_subscription(JointState, "/joint_states", self.on_state, qos.CONTROL)
        self.create_subscription(Imu, "/imu", self.on_imu, qos.CONTROL)
        self.create_subscription(MotionTarget, "/top/target", self.on_target, qos.CONTROL)
        self._imu: dict[int, Imu] = {}
        self._target: dict[int, MotionTarget] = {}
        self._pending: deque[JointState] = deque(maxlen=5)
        self._ticks: TickSync[JointCommand] = TickSync()
        self._holding = ""
        self.latency_ms: deque[float] = deque(maxlen=1000)
        self.set_state("running" if self.controller else "running (stiff_stance: legs held at the stance)", ready=True)

    def _valid(self, topic: str, check) -> bool:
        """Validate an input on arrival: a bad message is rejected and counted, never queued."""
        try:
            check()
        except Exception as e:
            self.reject(topic, type(e).__name__, str(e))
            return False
        return True

    def on_imu(self, msg: Imu) -> None:
        o, w = msg.orientation, msg.angular_velocity
        if not self._valid(
            "/imu",
            lambda: (
                finite_array("imu.orientation", [o.w, o.x, o.y, o.z], 4),
                finite_array("imu.angular_velocity", [w.x, w.y, w.z], 3),
            ),
        ):
            return
        self._imu[stamp_to_ns(msg.header.stamp)] = msg
        self._prune(self._imu)
        self._try()

    def on_target(self, msg: MotionTarget) -> None:
        if not self._valid(
            "/top/target",
            lambda: (
                named_joint_array("target.position", msg.joint_names, msg.position, self.upper),
                named_joint_array("target.velocity", msg.joint_names, msg.velocity, self.upper),
                finite_array("target.base_orientation_6d", msg.base_orientation_6d, 6),
                self._check_encoder(msg),
            ),
        ):
            return
        self._target[stamp_to_ns(msg.header.stamp)] = msg
        self._prune(self._target)
        self._try()

    def _check_encoder(self, msg: MotionTarget) -> None:
        """A z from another encoder than the one the policy was trained on is refused, as TOP
        refuses it: the policy would read it without error and balance worse."""
        if self.controller is None or not self.controller.uses_latent or not msg.z:
            return
        rt = self.controller.runtime
        why = z_encoder_mismatch(msg.encoder_id, rt.encoder_id, "the lower body", rt.encoder)
        if why:
            raise ValueError(why)

    def on_state(self, msg: JointState) -> None:
        ns = stamp_to_ns(msg.header.stamp)
        if not self._valid(
            "/joint_states",
            lambda: (
                named_joint_array("joint_states.position", msg.name, msg.position, self.names),
                named_joint_array("joint_states.velocity", msg.name, msg.velocity, self.names),
            ),
        ):
            if self._ticks.is_new(ns):  # a new tick with a broken state: answer it with the hold pose
                self._ticks.take(ns)
                self._answer(msg, None, None, reason="non-finite or malformed /joint_states")
            return
        again = self._ticks.repeat(ns)
        if again is not None:
            # the sim repeats a state it has no complete answer for (a lockstep start on a slow
            # machine, where an answer can go out before the sim has matched us): answer it again
            self.pub.publish(again)
            return
        if not self._ticks.is_new(ns) or any(stamp_to_ns(m.header.stamp) == ns for m in self._pending):
            return
        if self.controller is None:  # the stiff stance answers from the state's stamp alone
            self._ticks.take(ns)
            self._answer(msg, None, None)
            return
        self._pending.append(msg)
        self._try()

    @staticmethod
    def _prune(d: dict) -> None:
        while len(d) > 20:
            del d[min(d)]

    def _try(self) -> None:
        """Answer pending states whose /imu and /top/target have arrived (or gone stale)."""
        while self._pending:
            js = self._pending[0]
            ns = stamp_to_ns(js.header.stamp)
            imu, target = self._imu.get(ns), self._target.get(ns)
            if imu is None or target is None:
                newest = max(self._pending, key=lambda m: stamp_to_ns(m.header.stamp))
                if stamp_to_ns(newest.header.stamp) - ns < self.params.stale_timeout * 1e9:
                    return  # wait for the matching inputs
                imu = imu or (self._imu[max(self._imu)] if self._imu else None)
                target = target or (self._target[max(self._target)] if self._target else None)
            self._pending.popleft()
            self._ticks.take(ns)
            self._answer(js, imu, target)

    def _answer(self, js: JointState, imu: Imu | None, target: MotionTarget | None, reason: str = "") -> None:
        t0 = time.perf_counter()
        ns = stamp_to_ns(js.header.stamp)
        if self.controller is None:
            answer = JointCommand(
                header=js.header, joint_names=self.legs, position=self.default_legs, kp=self.hold_kp, kd=self.hold_kd
            )
            self._ticks.answered(ns, answer)
            self.pub.publish(answer)
            self.latency_ms.append((time.perf_counter() - t0) * 1e3)
            return
        if not reason:  # else the caller already knows why this tick holds
            if imu is None or target is None:
                reason = "no /imu or /top/target yet"
            elif (
                ns - stamp_to_ns(imu.header.stamp) > self.params.stale_timeout * 1e9
                or ns - stamp_to_ns(target.header.stamp) > self.params.stale_timeout * 1e9
            ):
                reason = "stale /imu or /top/target"
        legs = self.default_legs
        if not reason:
            try:
                q = named_joint_array("joint_states.position", js.name, js.position, self.names)
                dq = named_joint_array("joint_states.velocity", js.name, js.velocity, self.names)
                o = imu.orientation
                quat = finite_array("imu.orientation", [o.w, o.x, o.y, o.z], 4)
                w = imu.angular_velocity
                gyro = finite_array("imu.angular_velocity", [w.x, w.y, w.z], 3)
                tq = named_joint_array("target.position", target.joint_names, target.position, self.upper)
                tdq = named_joint_array("target.velocity", target.joint_names, target.velocity, self.upper)
                ori = finite_array("target.base_orientation_6d", target.base_orientation_6d, 6)
                z = None
                if self.controller.uses_latent:
                    z = finite_array("target.z", target.z, self.controller.builder.layout.latent_dim)
                if self._phase == 0:  # the policy's own tick; in between its command holds
                    self._last_legs = self.controller.step(q, dq, quat, gyro, tq, tdq, ori, z).tolist()
                legs = self._last_legs
                if self.lean is not None:  # every control tick, as the simulator's torques change
                    tau = named_joint_array("joint_states.effort", js.name, js.effort, self.names)
                    legs = (np.asarray(legs) + self.lean.update(q, dq, tau, quat)).tolist()
                self._phase = (self._phase + 1) % self.decimation
                self.accept()
            except Exception as e:
                reason = f"bad input: {e}"
                self.reject("inputs", type(e).__name__, str(e))
        if reason != self._holding:
            if reason:
                self.get_logger().warning(f"holding the default leg pose: {reason}")
            elif self._holding:
                self.get_logger().info("inputs healthy again: policy in control")
            self._holding = reason
            self.set_state(f"holding: {reason}" if reason else "running")
        if reason:
            self.controller.reset()
            if self.lean is not None:
                self.lean.reset()
            self._phase = 0
        if reason:
            gains = {"kp": self.hold_kp, "kd": self.hold_kd}
        elif self.controller.runtime.leg_gains != "policy":  # a policy trained on other gains: send them
            gains = {"kp": self.controller.runtime.leg_kp.tolist(), "kd": self.controller.runtime.leg_kd.tolist()}
        else:
            gains = {}
        answer = JointCommand(header=js.header, joint_names=self.legs, position=legs, **gains)
        self._ticks.answered(ns, answer)
        self.pub.publish(answer)
        self.latency_ms.append((time.perf_counter() - t0) * 1e3)


def main(args=None) -> None:
    raise SystemExit(run(LowerBodyPolicy, args))


if __name__ == "__main__":
    main()

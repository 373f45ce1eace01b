"""time_optimizer: buffers the reference and publishes the re-timed target every control tick.

A tick is a new /joint_states stamp (sim time): the node answers each state with exactly one
/top/target stamped like it, which makes lockstep graphs deterministic. Reference comes from
/reference/clip (MotionClip, with z) or, when ``use_latent`` is false, /reference/motion.
Holds (never extrapolates) on a starved buffer, stale or non-finite robot state, end of motion.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
from sensor_msgs.msg import Imu, JointState

from top_core.retiming import FRAME_PERIOD, MODES, POLICY_MODES, TimeOptimizerCore
from top_core.robots import get_robot
from top_core.rotations import IDENTITY_6D
from top_core.ticks import TickSync
from top_msgs.msg import MotionClip, MotionFrame, MotionTarget
from top_policies.model_metadata import z_encoder_mismatch
from top_policies.time_optimizer import make_dt_source
from top_ros import qos
from top_ros.conversions import finite_array, named_joint_array, stamp_to_ns
from top_ros.node import TopNode, run
from top_ros.params import declare, param


@dataclass(frozen=True)
class TimeOptimizerParams:
    mode: str = param("fixed", "dt source", choices=MODES)
    fixed_dt: float = param(0.01, "dt in fixed mode (s per source interval)", 0.01, 0.1)
    control_period: float = param(0.02, "control tick (s)", 0.002, 0.1)
    policy_period: float = param(
        0.0,
        "how often the dt source runs (s; 0: every control tick): a whole multiple of control_period, "
        "e.g. 0.02 for the TOP policy (trained at 0.02 s) in a 0.01 s loop, its dt held in between",
        0.0,
        0.1,
    )
    horizon: int = param(10, "dt chunk length N", 1, 100)
    k: float = param(0.5, "chunk weight decay w_i = exp(-k i)", 0.0, 10.0)
    weight_order: str = param("oldest_first", "which prediction w_0 weights", choices=("oldest_first", "newest_first"))
    use_latent: bool = param(True, "read /reference/clip (with z); false: /reference/motion")
    model_dir: str = param("models/top", "TOP policy folder (modes top, no_chunk, no_prior)")
    speed_limit: float = param(1.0, "speed_limit mode: fastest upper-body joint speed allowed (rad/s)", 0.001, 100.0)
    lookahead: float = param(0.3, "speed_limit / zmp_preview: look-ahead window (s of source time)", 0.0, 5.0)
    zmp_margin: float = param(
        0.02, "zmp_preview mode: margin of the predicted ZMP to the support polygon (m)", 0.0, 0.2
    )
    state_timeout: float = param(0.1, "sim s after which robot state is stale: hold", 0.0, 10.0)
    max_lag: float = param(1.0, "live sources: bound on the lag behind the operator (s); caught up smoothly", 0.1, 10.0)
    live_sync: bool = param(
        False,
        "lockstep with a live source paced on /clock: answer the tick at sim time t only "
        "once the live clip's frames up to operator time t - t_first have arrived (the "
        "buffer then holds the same frames at every tick of every run)",
    )
    reference_margin: float = param(
        0.0,
        "lockstep with a recorded clip: answer a tick only once the clip's frames "
        "reach this many s of source time past the playhead (or its last frame): "
        "what a tick looks ahead at never depends on delivery timing (0: off)",
        0.0,
        10.0,
    )
    wait_for_reference: bool = param(
        False,
        "publish no target before the first reference frame (a lockstep sim then "
        "starts with the motion, at t=0, as the fast evaluator does)",
    )


class TimeOptimizer(TopNode):
    def __init__(self, **kwargs):
        super().__init__("time_optimizer", **kwargs)
        p = self.params = declare(self, TimeOptimizerParams)
        self.robot = get_robot()
        self.upper = list(self.robot.upper_joint_names)
        policy_period = p.policy_period or p.control_period
        dt_source, self.policy = make_dt_source(
            p.mode,
            self.robot,
            policy_period,
            p.horizon,
            model_dir=p.model_dir,
            speed_limit=p.speed_limit,
            lookahead=p.lookahead,
            zmp_margin=p.zmp_margin,
        )
        self.core = TimeOptimizerCore(
            p.mode,
            p.fixed_dt,
            p.control_period,
            p.horizon,
            p.k,
            p.weight_order,
            dt_source,
            max_lag=p.max_lag,
            policy_period=policy_period,
        )
        self.pub = self.create_publisher(MotionTarget, "/top/target", qos.CONTROL_OUT)
        if p.use_latent:
            self.create_subscription(MotionClip, "/reference/clip", self.on_clip, qos.REFERENCE)
        else:
            self.create_subscription(MotionFrame, "/reference/motion", self.on_frame, qos.REFERENCE)
        self.create_subscription(JointState, "/joint_states", self.on_state, qos.CONTROL)
        self.create_subscription(Imu, "/imu", self.on_imu, qos.CONTROL)
        self._ticks: TickSync[MotionTarget] = TickSync()
        # source id -> the encoder its clip's z came from, forwarded in each target so the lower
        # body can check its z as TOP does; the newest few sources (a graph plays one at a time)
        self._encoder_ids: OrderedDict[str, str] = OrderedDict()
        self._imu = None
        self._pending: JointState | None = None
        self._sync_clip = None  # live_sync: the live clip being followed and the stamp of its first tick
        self._sync_t0 = 0
        self._running_state = f"running ({p.mode}, dt={p.fixed_dt})"
        self._hold_reported = ""
        self.set_state(self._running_state, ready=True)

    def on_clip(self, msg: MotionClip) -> None:
        z = np.asarray(msg.z, dtype=np.float32)
        if not np.all(np.isfinite(z)):
            self.reject("/reference/clip", "non_finite", "z contains NaN or inf")
            return
        if self.policy is not None:
            want, name = getattr(self.policy, "encoder_id", ""), self.policy.meta.get("encoder")
            why = z_encoder_mismatch(msg.encoder_id, want, "TOP", name)
            if why:
                self.reject("/reference/clip", "encoder_mismatch", why)
                return
        # before the frame goes in: adding it may answer a pending tick at once
        self._encoder_ids[msg.frame.source_id] = msg.encoder_id
        self._encoder_ids.move_to_end(msg.frame.source_id)
        while len(self._encoder_ids) > 8:
            self._encoder_ids.popitem(last=False)
        self._add(msg.frame, z, "/reference/clip")

    def on_frame(self, msg: MotionFrame) -> None:
        self._add(msg, None, "/reference/motion")

    def _add(self, f: MotionFrame, z, topic: str) -> None:
        try:
            q = named_joint_array("position", f.joint_names, f.position, self.upper)
            dq = named_joint_array("velocity", f.joint_names, f.velocity, self.upper)
            ori = finite_array("base_orientation_6d", f.base_orientation_6d, 6)
            self.core.add_frame(f.source_id, f.frame_index, q, dq, ori, z, f.last_frame, f.live)
        except Exception as e:  # never let a bad frame kill the executor
            self.reject(topic, type(e).__name__, str(e))
            return
        self.accept()
        self._try_pending()

    def on_imu(self, msg: Imu) -> None:
        self._imu = msg
        self._try_pending()

    def _inputs_ready(self, ns: int) -> bool:
        """Whether the tick at stamp ``ns`` has what it observes: its own /imu (policy modes) and,
        with live_sync, the live clip's frames up to that tick."""
        if self.core.mode in POLICY_MODES and (self._imu is None or stamp_to_ns(self._imu.header.stamp) < ns):
            return False
        if self.params.reference_margin > 0.0:
            cur = self.core.current or (self.core.clips[0] if self.core.clips else None)
            head = self.core.playhead.time if self.core.current is not None and self.core.playhead else 0.0
            if (
                cur is not None
                and not cur.live
                and not cur.buffer.final
                and cur.buffer.newest_time < head + self.params.reference_margin
            ):
                return False
        if not self.params.live_sync:
            return True
        clip = self.core.clips[-1] if self.core.clips else self.core.current
        if clip is None or not clip.live or clip.buffer.final:
            return True
        if clip is not self._sync_clip:
            self._sync_clip, self._sync_t0 = clip, ns
        return clip.buffer.newest_time >= (ns - self._sync_t0) * 1e-9 - 1e-9

    def _try_pending(self) -> None:
        if self._pending is not None and self._inputs_ready(stamp_to_ns(self._pending.header.stamp)):
            js, self._pending = self._pending, None
            self._tick(js)

    def _robot_state(self, js: JointState) -> SimpleNamespace:
        """What TOP observes: joint state and IMU of the same tick (or within state_timeout)."""
        imu = self._imu
        if (
            imu is None
            or stamp_to_ns(js.header.stamp) - stamp_to_ns(imu.header.stamp) > self.params.state_timeout * 1e9
        ):
            raise ValueError("no fresh /imu for this tick")
        names = list(self.robot.joint_names)
        o, w = imu.orientation, imu.angular_velocity
        return SimpleNamespace(
            q=named_joint_array("position", js.name, js.position, names),
            dq=named_joint_array("velocity", js.name, js.velocity, names),
            base_quat=finite_array("imu.orientation", [o.w, o.x, o.y, o.z], 4),
            base_ang_vel=finite_array("imu.angular_velocity", [w.x, w.y, w.z], 3),
        )

    def on_state(self, msg: JointState) -> None:
        ns = stamp_to_ns(msg.header.stamp)
        again = self._ticks.repeat(ns)
        if again is not None:
            self.pub.publish(again)  # a repeated state is not a new tick: the same answer again
            return
        if not self._ticks.is_new(ns):
            return
        self._ticks.take(ns)
        if not self._inputs_ready(ns):
            if self._pending is not None:
                self._tick(self._pending)  # the previous tick never got its inputs: answer it (it may hold)
            self._pending = msg  # wait for this very tick's /imu (TOP observes it) or live frames
            return
        self._tick(msg)

    def _tick(self, msg: JointState) -> None:
        hold = ""
        try:
            finite_array("joint_states.position", msg.position)
            finite_array("joint_states.velocity", msg.velocity)
        except Exception as e:
            self.reject("/joint_states", "non_finite", str(e))
            hold = "stale_state"
        context = {}
        if self.core.mode in POLICY_MODES and not hold:
            try:
                context = {"state": self._robot_state(msg)}
            except Exception as e:
                self.reject("/imu", "stale_or_bad", str(e))
                hold = "stale_state"
        try:
            target = self.core.tick(hold=hold, context=context)
        except Exception as e:
            self.reject("/top/target", type(e).__name__, f"tick failed: {e}")
            return
        if target is None and self.params.wait_for_reference:
            self._ticks.release()  # unanswered: the sim's repeat of this state is a tick again
            return
        out = MotionTarget()
        out.header.stamp = msg.header.stamp
        out.mode = self.core.mode
        if target is None:
            out.holding = True
            out.hold_reason = "waiting_for_reference"
            out.joint_names = self.upper
            out.position = self.robot.default_positions[self.robot.upper_indices].tolist()
            out.velocity = [0.0] * len(self.upper)
            out.base_orientation_6d = IDENTITY_6D.tolist()
            out.applied_dt = self.core.fixed_dt
            out.slow_factor = out.applied_dt / FRAME_PERIOD
        else:
            out.source_id = self.core.current.source_id
            out.joint_names = self.upper
            out.position = target.position.tolist()
            out.velocity = target.velocity.tolist()
            out.base_orientation_6d = target.orientation_6d.tolist()
            out.z = [] if target.latent is None else target.latent.tolist()
            out.encoder_id = self._encoder_ids.get(out.source_id, "") if out.z else ""
            out.playhead = target.playhead
            out.applied_dt = target.applied_dt
            out.dt_chunk = self.core.last_chunk.tolist()
            out.slow_factor = target.slow_factor
            out.lag = target.lag if self.core.current.live else 0.0
            out.holding = target.holding
            out.hold_reason = target.hold_reason
            out.motion_complete = target.complete
        self._report_hold(out.hold_reason if out.holding else "", out.source_id)
        self._ticks.answered(stamp_to_ns(msg.header.stamp), out)
        self.pub.publish(out)

    def _report_hold(self, reason: str, source_id: str) -> None:
        """Say in the node's status when the playhead holds and why (once per change)."""
        if reason == self._hold_reported:
            return
        self._hold_reported = reason
        live = self.core.current is not None and self.core.current.live
        why = {
            "starved": "the live source sent no new frame (operator silent?)" if live else "the reference ran dry",
            "stale_state": "the robot state is stale",
            "end_of_motion": "end of the motion",
            "waiting_for_reference": "waiting for a reference",
        }.get(reason, reason)
        self.set_state(f"holding {source_id or '-'}: {why}" if reason else self._running_state)


def main(args=None) -> None:
    raise SystemExit(run(TimeOptimizer, args))


if __name__ == "__main__":
    main()

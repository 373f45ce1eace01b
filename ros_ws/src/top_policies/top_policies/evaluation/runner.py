"""Fast evaluation: the graph's components in one process (no DDS), on the graph's physics
(sim_bridge's Simulator: 2 ms steps, torque PD in Python). Per tick, exactly what the nodes do:
time optimizer tick -> upper-body PD targets + lower-body policy -> sim step.

Controllers (``--controller``): ``fixed:<dt>``, ``top``, ``no_chunk``, ``no_prior``, ``fixed_root``
(base pinned, the upper body tracks the reference at the original speed: the accuracy reference),
the baseline re-timers ``speed_limit:<V>`` and ``zmp_preview[:<margin>]``, and any of fixed /
speed_limit / zmp_preview on the ``stiff_stance+`` lower body (no learning: the legs held at the
stance with the robot module's stiff hold gains). ``residual+lean+<...>`` and
``stiff_stance+lean+<...>`` add the stance lean (top_core.lean: the body leaned about the ankles
so that the static CoM, with the payload the arms' torques reveal, stays over the feet).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from top_core.errors import ConfigError
from top_core.retiming import POLICY_MODES, WEIGHT_ORDERS, TimeOptimizerCore
from top_core.retiming.retimers import RETIMER_MODES
from top_core.robots import get_robot
from top_policies.evaluation.metrics import EpisodeLog
from top_policies.evaluation.recorder import EpisodeRecorder
from top_policies.time_optimizer import make_dt_source
from top_sim_bridge.config import SimConfig
from top_sim_bridge.simulator import Simulator


@dataclass(frozen=True)
class ControllerSpec:
    name: str
    mode: str  # fixed | top | no_chunk | no_prior | speed_limit | zmp_preview | fixed_root
    fixed_dt: float = 0.01
    lower_dir: str = "models/lower_body"
    top_dir: str = "models/top"
    encoder_dir: str = "models/vae"
    k: float = 0.5
    weight_order: str = "oldest_first"
    horizon: int = 10
    lower: str = "policy"  # policy | stiff_stance (legs held at the stance, hold gains)
    speed_limit: float = 1.0  # rad/s (speed_limit)
    zmp_margin: float = 0.02  # m (zmp_preview)
    lookahead: float = 0.3  # s of source time (speed_limit, zmp_preview)
    # TOP takes the z of encoder_dir though it was trained on another encoder's (of the same
    # width): the paper's encoder swap (appendix, "Analysis of Lower-Body Policy Changes")
    top_encoder_swap: bool = False
    # the stance lean under the lower body (top_core.lean): residual or stiff stance only
    lean: bool = False

    @property
    def uses_top_policy(self) -> bool:
        return self.mode in POLICY_MODES

    @property
    def uses_retimer(self) -> bool:
        return self.mode in RETIMER_MODES

    @property
    def blends(self) -> bool:
        """Whether chunks of more than one dt are blended (the k / ordering settings matter)."""
        return (self.uses_top_policy or self.uses_retimer) and self.horizon > 1

    @property
    def uses_lower_policy(self) -> bool:
        return self.mode != "fixed_root" and self.lower == "policy"

    @property
    def uses_latent(self) -> bool:
        """Whether z reaches the controller's learned parts: the lower-body policy, or TOP (each
        also decides by its own metadata whether it takes z; the stiff stance never does)."""
        if self.mode == "no_prior":
            return False
        return self.lower != STIFF_STANCE or self.uses_top_policy

    @property
    def time_optimizer_mode(self) -> str:
        """The time optimizer's mode for this controller (fixed_root plays at a fixed dt)."""
        return "fixed" if self.mode in ("fixed", "fixed_root") else self.mode

    @classmethod
    def parse(cls, text: str, **dirs) -> ControllerSpec:
        for lower in (STIFF_STANCE, RESIDUAL):
            head = f"{lower}+{LEAN}+"
            if text.startswith(head):
                rest = text[len(head) :]
                if rest.split("+")[0] in (STIFF_STANCE, RESIDUAL, LEAN):
                    raise ConfigError(f"controller {text!r}: {head} pairs with what {lower}+ pairs with, once")
                spec = replace(cls.parse(f"{lower}+{rest}", **dirs), name=text, lean=True)
                # a TOP under the lean is the one trained over it: its folder + "_lean"
                # (models/top_residual_lean); the lean changes what TOP's actions do to the robot
                return replace(spec, top_dir=spec.top_dir.rstrip("/") + "_lean") if spec.uses_top_policy else spec
        if text.startswith(f"{LEAN}+"):
            raise ConfigError(
                f"controller {text!r}: the stance lean goes under a stance-holding lower body: "
                f"{STIFF_STANCE}+{LEAN}+<...> or {RESIDUAL}+{LEAN}+<...>"
            )
        if text.startswith(f"{STIFF_STANCE}+"):
            rest = text[len(STIFF_STANCE) + 1 :]
            if rest in STIFF_TOPS or rest.startswith("top:"):
                # a TOP trained on the stiff stance (models/top_stiff, its ablations beside it),
                # with the k settings of top:k=... and the encoder named in its policy.json
                inner = cls.parse(rest, **{k: v for k, v in dirs.items() if k != "top_dir"})
                d = _siblings(dirs, "_stiff" + STIFF_TOPS.get(rest, ""), ("top_dir", "top"))
                d = _paired_encoder(d, top_encoder(d.get("top_dir", ""))) if inner.mode != "no_prior" else d
                return replace(
                    inner,
                    name=text,
                    lower=STIFF_STANCE,
                    top_dir=d["top_dir"],
                    encoder_dir=d.get("encoder_dir", inner.encoder_dir),
                )
            inner = cls.parse(rest, **dirs)
            if inner.mode not in ("fixed", *RETIMER_MODES):
                raise ConfigError(
                    f"controller {text!r}: {STIFF_STANCE} pairs with fixed:<dt>, speed_limit:<V>, "
                    f"zmp_preview[:<margin>], or a TOP trained on it: {', '.join(STIFF_TOPS)}, "
                    "top:k=<k>[:<order>] (models/top_stiff and its ablations)"
                )
            return replace(inner, name=text, lower=STIFF_STANCE)
        if text.startswith(f"{RESIDUAL}+"):
            # the learned residual over the stiff stance (models/lower_body_residual beside the
            # default lower body) on the encoder it was trained with, and its TOP when trained
            rest = text[len(RESIDUAL) + 1 :]
            if rest.split("+")[0] in (STIFF_STANCE, RESIDUAL) or rest == "fixed_root":
                raise ConfigError(
                    f"controller {text!r}: {RESIDUAL} pairs with fixed:<dt>, speed_limit:<V>, "
                    "zmp_preview[:<margin>], top or top:k=<k>[:<order>] (models/top_residual), "
                    "no_prior or no_chunk (their ablations)"
                )
            if rest == "no_prior":
                # both learned parts without z: the residual trained with --no-latent
                # (models/lower_body_residual_no_prior) and its TOP (models/top_residual_no_prior)
                d = _siblings(dirs, "_residual_no_prior", ("lower_dir", "lower_body"), ("top_dir", "top"))
                return replace(cls.parse(rest, **d), name=text)
            if rest == "no_chunk":
                # TOP trained with N = 1 on the residual (models/top_residual_no_chunk)
                d = _siblings(dirs, "_residual", ("lower_dir", "lower_body"))
                d = _siblings(d, "_residual_no_chunk", ("top_dir", "top"))
                d = _paired_encoder(d, lower_encoder(d.get("lower_dir", "")))
                return replace(cls.parse(rest, **d), name=text)
            d = _siblings(dirs, "_residual", ("lower_dir", "lower_body"), ("top_dir", "top"))
            d = _paired_encoder(d, lower_encoder(d.get("lower_dir", "")))
            return replace(cls.parse(rest, **d), name=text)
        if text.startswith("fixed:"):
            return cls(text, "fixed", fixed_dt=_number(text, text.split(":", 1)[1], 0.01, 0.1), **dirs)
        if text.startswith("speed_limit:"):
            return cls(text, "speed_limit", speed_limit=_number(text, text.split(":", 1)[1], 1e-3, 100.0), **dirs)
        if text == "zmp_preview" or text.startswith("zmp_preview:"):
            margin = _number(text, text.split(":", 1)[1], 0.0, 0.2) if ":" in text else 0.02
            return cls(text, "zmp_preview", zmp_margin=margin, **dirs)
        if text in ("top", "fixed_root"):
            return cls(text, text, **dirs)
        if text.startswith("top:"):  # the k sensitivity study: top:k=<k>[:oldest_first|newest_first]
            parts = text.split(":")[1:]
            if not parts[0].startswith("k=") or len(parts) > 2 or (len(parts) == 2 and parts[1] not in WEIGHT_ORDERS):
                raise ConfigError(f"controller {text!r}: expected top:k=<k>[:{'|'.join(WEIGHT_ORDERS)}]")
            try:
                k = float(parts[0][2:])
            except ValueError:
                raise ConfigError(f"controller {text!r}: k {parts[0][2:]!r} is not a number") from None
            if not (np.isfinite(k) and k >= 0.0):
                raise ConfigError(f"controller {text!r}: k must be a finite number >= 0")
            return cls(text, "top", k=k, weight_order=parts[1] if len(parts) == 2 else "oldest_first", **dirs)
        if text == "no_prior":
            # the ablation pairs the no-prior TOP with the lower-body policy trained without z
            return cls(
                text, "no_prior", **_siblings(dirs, "_no_prior", ("lower_dir", "lower_body"), ("top_dir", "top"))
            )
        if text == "no_chunk":
            # TOP trained with N = 1 (models/top_no_chunk), on the same lower-body policy
            return cls(text, "no_chunk", horizon=1, **_siblings(dirs, "_no_chunk", ("top_dir", "top")))
        raise ConfigError(f"controller {text!r} is not one of {CONTROLLER_FORMS}")


STIFF_STANCE = "stiff_stance"
RESIDUAL = "residual"
LEAN = "lean"
# the TOPs trained on the stiff stance: controller text after "stiff_stance+" -> folder suffix
# after models/top_stiff
STIFF_TOPS = {"top": "", "no_prior": "_no_prior", "no_chunk": "_no_chunk"}
CONTROLLER_FORMS = (
    "fixed:<dt>, speed_limit:<V rad/s>, zmp_preview[:<margin m>], top, top:k=<k>[:<order>], "
    f"no_chunk, no_prior, fixed_root, {STIFF_STANCE}+<fixed:..|speed_limit:..|zmp_preview..|top|top:k=..|"
    f"no_prior|no_chunk>, {RESIDUAL}+<fixed:..|speed_limit:..|zmp_preview..|top|top:k=..|no_prior|no_chunk>, "
    f"{STIFF_STANCE}+{LEAN}+<...>, {RESIDUAL}+{LEAN}+<...>"
)


def _number(text: str, value: str, lo: float, hi: float) -> float:
    try:
        x = float(value)
    except ValueError:
        raise ConfigError(f"controller {text!r}: {value!r} is not a number") from None
    if not (lo <= x <= hi):
        raise ConfigError(f"controller {text!r}: {value} is outside [{lo}, {hi}]")
    return x


def top_encoder(top_dir: str) -> str:
    """The folder name of the encoder a TOP in ``top_dir`` was trained with when it takes z
    (its policy.json's "encoder"); "" when it takes no z, or the folder holds no readable model."""
    import json

    try:
        with open(os.path.join(top_dir, "policy.json"), encoding="utf-8") as f:
            meta = json.load(f)
        return str(meta.get("encoder", "")) if int(meta.get("latent_dim", 0)) > 0 else ""
    except (OSError, ValueError, TypeError):
        return ""


def lower_encoder(lower_dir: str) -> str:
    """The folder name of the encoder a lower-body policy in ``lower_dir`` was trained with when
    it takes z (its policy.json's config.encoder); "" when it takes no z, or the folder holds no
    readable model."""
    import json

    try:
        with open(os.path.join(lower_dir, "policy.json"), encoding="utf-8") as f:
            meta = json.load(f)
        return os.path.basename(os.path.normpath(meta["config"]["encoder"])) if meta.get("use_latent") else ""
    except (OSError, ValueError, TypeError, KeyError):
        return ""


def _paired_encoder(d: dict, enc: str) -> dict:
    """``d`` with the default encoder folder (models/vae) replaced by its sibling ``enc``, the
    encoder a model of ``d`` was trained with (e.g. vae_mtr); an explicit other folder, or no
    ``enc``, leaves it."""
    path = d.get("encoder_dir", os.path.join("models", "vae"))
    if enc and os.path.basename(os.path.normpath(path)) == "vae":
        d = {**d, "encoder_dir": os.path.join(os.path.dirname(os.path.normpath(path)), enc)}
    return d


def _siblings(dirs: dict, suffix: str, *keys: tuple[str, str]) -> dict:
    """The ablation's model folders: <folder><suffix> beside each default-named folder."""
    d = dict(dirs)
    for key, default in keys:
        path = d.get(key, os.path.join("models", default))
        if os.path.basename(os.path.normpath(path)) == default:
            d[key] = os.path.join(os.path.dirname(os.path.normpath(path)), f"{default}{suffix}")
    return d


def push_of(source_id: str, duration: float, speed: float) -> tuple[float, np.ndarray]:
    """The push-recovery study's push of a clip: (sim time, base velocity change). One horizontal
    impulse of ``speed`` m/s at a random time in [1 s, the clip's source duration] and a random
    heading, both drawn from the clip's id, so every controller gets the same push."""
    import zlib

    rng = np.random.default_rng(zlib.crc32(source_id.encode()))
    t = float(rng.uniform(1.0, max(duration, 1.0)))
    heading = float(rng.uniform(0.0, 2.0 * np.pi))
    return t, np.array([speed * np.cos(heading), speed * np.sin(heading), 0.0])


class Evaluator:
    """``push_mps`` > 0: the push-recovery study, one base push per clip (:func:`push_of`)."""

    def __init__(self, spec: ControllerSpec, sim_config: SimConfig | None = None, push_mps: float = 0.0):
        if not (np.isfinite(push_mps) and 0.0 <= push_mps <= 5.0):
            raise ConfigError(f"push {push_mps} m/s: expected a speed in [0, 5] m/s")
        self.push_mps = float(push_mps)
        self.spec = spec
        self.robot = get_robot()
        base = sim_config or SimConfig()
        self.sim = Simulator(SimConfig(**{**base.__dict__, "fixed_base": spec.mode == "fixed_root"}))
        # kinematic twin for the fixed-root reference hand poses
        self._ref_sim = Simulator(SimConfig(fixed_base=True))
        self.controller = None
        if spec.uses_lower_policy:
            from top_policies.lower_body.controller import LowerBodyController
            from top_policies.lower_body.runtime import LowerBodyRuntime

            rt = LowerBodyRuntime(spec.lower_dir, self.robot, base.control_period)
            self.controller = LowerBodyController(rt, self.robot)
        self.dt_source, self.top = make_dt_source(
            spec.time_optimizer_mode,
            self.robot,
            base.control_period,
            spec.horizon,
            model_dir=spec.top_dir,
            speed_limit=spec.speed_limit,
            lookahead=spec.lookahead,
            zmp_margin=spec.zmp_margin,
        )
        self.encoder = None
        lower_z = self.controller is not None and self.controller.uses_latent
        top_z = self.top is not None and self.top.latent_dim > 0
        if spec.uses_latent and (lower_z or top_z):
            from top_core.errors import ModelMetadataError
            from top_policies.vae.runtime import EncoderRuntime

            self.encoder = EncoderRuntime(spec.encoder_dir, self.robot)
            trained_on = []
            if top_z and spec.top_encoder_swap:  # any encoder's z, of TOP's width
                if self.top.latent_dim != self.encoder.latent_dim:
                    raise ModelMetadataError(
                        f"{spec.top_dir}: TOP takes a {self.top.latent_dim}-d z, but the swapped-in encoder "
                        f"{spec.encoder_dir} writes a {self.encoder.latent_dim}-d one"
                    )
            elif top_z:
                trained_on.append((spec.top_dir, "TOP", self.top.encoder_id, self.top.meta.get("encoder")))
            if lower_z:
                rt = self.controller.runtime
                trained_on.append((spec.lower_dir, "the lower body", rt.encoder_id, rt.encoder))
            for folder, what, want, name in trained_on:
                if want and want != self.encoder.id:
                    raise ModelMetadataError(
                        f"{folder}: {what} was trained on z of encoder {want} ({name or 'unnamed'}), but "
                        f"{spec.encoder_dir} is encoder {self.encoder.id}; pass its encoder folder (--encoder)"
                    )
        # the legs' gains: the hold gains for the stiff stance (legs commanded to the default pose),
        # or those the lower-body policy was trained with; none given: the robot's defaults
        gains = (
            "hold"
            if spec.lower == STIFF_STANCE
            else (self.controller.runtime.leg_gains if self.controller is not None else "policy")
        )
        kp, kd = self.robot.gains(gains)
        self._gains = {"kp": kp, "kd": kd} if gains != "policy" else {}
        if self.top is not None:
            trained_lean = bool(self.top.meta.get("config", {}).get("env", {}).get("lower", {}).get("stance_lean"))
            if trained_lean != spec.lean:
                from top_core.errors import ModelMetadataError

                raise ModelMetadataError(
                    f"{spec.top_dir}: TOP was trained {'with' if trained_lean else 'without'} the stance lean "
                    f"under its lower body, but controller {spec.name!r} runs it "
                    f"{'with' if spec.lean else 'without'}; pick the controller that matches "
                    "(<lower>+lean+top runs the TOP trained over the lean)"
                )
        self.lean = None
        if spec.lean:
            from top_core.lean import StanceLean

            self.lean = StanceLean(self.robot, base.control_period)

    def _core(self) -> TimeOptimizerCore:
        s = self.spec
        dt = s.fixed_dt if s.mode == "fixed" else 0.01
        return TimeOptimizerCore(
            s.time_optimizer_mode, dt, self.sim.config.control_period, s.horizon, s.k, s.weight_order, self.dt_source
        )

    def run_clip(self, clip, max_time: float = 200.0, on_tick: Callable[[Simulator], None] | None = None) -> EpisodeLog:
        """Execute one clip from the standing pose until it completes, the robot falls, or max_time.
        ``on_tick(sim)``, when given, sees the simulator after every control period (diagnostics)."""
        from top_policies.latents import clip_latents

        robot, sim = self.robot, self.sim
        sim.reset()
        if self.controller is not None:
            self.controller.reset()
        if self.top is not None:
            self.top.reset()
        if self.lean is not None:
            self.lean.reset()
        core = self._core()
        z = clip_latents(self.encoder, clip.positions, clip.velocities) if self.encoder is not None else None
        names = list(clip.joint_names)
        order = [names.index(n) for n in robot.upper_joint_names]
        pos, vel = clip.positions[:, order], clip.velocities[:, order]
        n = len(pos)
        for i in range(n):
            core.add_frame(clip.source_id, i, pos[i], vel[i], None, None if z is None else z[i], last=i == n - 1)
        rec = EpisodeRecorder(robot, clip.source_id, n, sim.config.control_period, self._base_start, self._ref_sim)
        push_t, push_dv = push_of(clip.source_id, (n - 1) * 0.01, self.push_mps) if self.push_mps else (None, None)
        up, leg = robot.upper_indices, robot.leg_indices
        all_names = list(robot.joint_names)
        q_cmd = robot.default_positions.copy()
        dq_cmd = np.zeros(27)
        while sim.time < max_time:
            st = sim.state()
            target = core.tick(context={"state": st, "sim": sim})
            q_cmd[up] = target.position
            dq_cmd[up] = target.velocity
            if self.controller is not None:
                q_cmd[leg] = self.controller.step(
                    st.q,
                    st.dq,
                    st.base_quat,
                    st.base_ang_vel,
                    target.position,
                    target.velocity,
                    target.orientation_6d,
                    target.latent,
                )
            else:
                q_cmd[leg] = robot.default_positions[leg]
            if self.lean is not None:
                q_cmd[leg] += self.lean.update(st.q, st.dq, st.tau, st.base_quat)
            sim.set_command(all_names, q_cmd, dq_cmd, **self._gains)
            if push_t is not None and sim.time >= push_t and rec.log.push_at is None:
                sim.push(delta_velocity=push_dv)
                rec.log.push_at = sim.time
            sim.step_control_period()
            if on_tick is not None:
                on_tick(sim)
            self._record(rec, target, q_cmd[leg].copy())
            if sim.fallen:
                rec.fell(sim.time)
                break
            if target.complete and rec.motion_complete(sim.time):
                break
        return rec.log

    def _record(self, rec: EpisodeRecorder, target, leg_cmd) -> None:
        sim, rm = self.sim, self.sim.robot_model
        d = sim.data
        st = sim.state()
        m = sim.stability()
        rec.record(
            sim.time,
            st.q,
            target.position.copy(),
            leg_cmd,
            d.site_xpos[rm.hand_sites].copy(),
            d.site_xmat[rm.hand_sites].reshape(2, 3, 3).copy(),
            st.base_quat,
            m.zml_distance,
            m.zmp_inside,
            target.applied_dt,
        )

    def _base_start(self) -> np.ndarray:
        """Where the robot's base starts: the default pose's, or a pinned base's position."""
        rm = self.sim.robot_model
        return rm.default_qpos()[0:3] if rm.free_base else self.sim.data.xpos[rm.base_body].copy()


def default_dirs(root: str | None = None) -> dict:
    """The committed model folders under ``root`` (default: TOP_ROOT, else the working directory)."""
    root = root if root is not None else os.environ.get("TOP_ROOT", ".")
    return {
        "lower_dir": os.path.join(root, "models/lower_body"),
        "top_dir": os.path.join(root, "models/top"),
        "encoder_dir": os.path.join(root, "models/vae"),
    }

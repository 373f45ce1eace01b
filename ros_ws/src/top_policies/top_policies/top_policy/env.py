"""TOP's training environment: the lower-body environment with the frozen lower-body policy in
the loop; TOP's action is a chunk of N dt values per tick, blended exactly like the node does
(:func:`top_core.retiming.chunk_weights`), and the blended dt drives the playhead.

Action mapping (:mod:`top_policies.top_policy.guide`): with the ``original`` guide a in
[-1, 1]^N -> dt = 0.01 + 0.045 (a + 1), so a = -1 is the original timing (the "initial guess" of
the supervised term) and a = 1 the slowest dt, 0.1 s; with a ``speed_limit:<V>`` guide the
action is a log-residual over the guide's chunk, dt = clip(g 10^a, 0.01, 0.1), a = 0 the guess.
Observation: goal m_t (36), latent z_t (64, absent for no_prior), robot state s_t (72:
the lower body's proprio vector with its last-action part zeroed), history h_t: the previous
chunk (N) and the previous applied dt; with a speed-limit guide, its chunk (N) last.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from top_core.retiming import DT_MAX, DT_MIN, chunk_weights
from top_core.rotations import IDENTITY_6D
from top_policies.lower_body.config import Curriculum
from top_policies.lower_body.env import LowerBodyEnv, MotionLibrary
from top_policies.lower_body.observation import projected_gravity_batch
from top_policies.top_policy import rewards as R
from top_policies.top_policy.config import TopEnvConfig
from top_policies.top_policy.guide import BatchSpeedLimitGuide, guess_action, parse_guide, residual_to_dt

INITIAL_GUESS_ACTION = -1.0
# Where a label's chunk entry is the original timing (dt = 0.01), every action at or below the
# one that maps to 0.01 plays 0.01 (the mapping saturates). The target is set this many decades
# inside the saturated side, so that the policy's small errors around it still play 0.01
# instead of slowing an easy motion half of the time.
LABEL_FLOOR_MARGIN = 0.2


def action_to_dt(a: np.ndarray) -> np.ndarray:
    return np.clip(DT_MIN + 0.5 * (DT_MAX - DT_MIN) * (np.clip(a, -1.0, 1.0) + 1.0), DT_MIN, DT_MAX)


def dt_to_action(dt: np.ndarray) -> np.ndarray:
    return 2.0 * (np.asarray(dt) - DT_MIN) / (DT_MAX - DT_MIN) - 1.0


class BatchChunkBlender:
    """Vectorised ChunkBlender: per env the last N chunks; blended dt per tick."""

    def __init__(self, n_envs: int, horizon: int, k: float, order: str):
        self.h = horizon
        self.k, self.order = k, order
        self.chunks = np.zeros((n_envs, horizon, horizon))  # [env, age, entry]
        self.count = np.zeros(n_envs, dtype=np.int64)
        self._w = {n: chunk_weights(n, k, order) for n in range(1, horizon + 1)}

    def reset(self, ids) -> None:
        self.count[ids] = 0

    def push(self, chunk: np.ndarray) -> np.ndarray:
        self.chunks[:, 1:] = self.chunks[:, :-1].copy()
        self.chunks[:, 0] = chunk
        self.count = np.minimum(self.count + 1, self.h)
        ages = np.arange(self.h)
        preds = self.chunks[:, ages, ages]  # prediction made `age` ticks ago for this tick
        out = np.empty(len(chunk))
        for n in range(1, self.h + 1):
            rows = self.count == n
            if rows.any():
                out[rows] = preds[rows, :n] @ self._w[n]
        return out


class TopEnv:
    """``labels`` (optional, one speed limit V per clip of ``motions``, :mod:`top_policy.labels`):
    the supervised term's target becomes, per tick, the speed-limit chunk at the clip's label
    (``sup_target``, in action units); without labels it is the guide's constant guess."""

    def __init__(
        self,
        cfg: TopEnvConfig,
        motions: MotionLibrary,
        lower_policy: Callable[[np.ndarray], np.ndarray],
        labels: list[float] | None = None,
    ):
        self.cfg = cfg
        lower_cfg = replace(cfg.lower, curriculum=Curriculum(enabled=False))  # full amplitude: alpha = 1
        self.lower = LowerBodyEnv(lower_cfg, motions)
        self.lower_policy = lower_policy
        self.num_envs = self.lower.num_envs
        self.horizon = cfg.horizon
        self.num_actions = cfg.horizon
        self.latent_dim = self.lower.latent_dim
        self.blender = BatchChunkBlender(self.num_envs, cfg.horizon, cfg.k, cfg.weight_order)
        self.chunk = np.full((self.num_envs, cfg.horizon), DT_MIN)
        self.last_chunk = self.chunk.copy()
        v = parse_guide(cfg.guide)
        self.guide = None if v is None else BatchSpeedLimitGuide(motions, v, cfg.horizon, cfg.lower.control_period)
        self.guess_action = guess_action(cfg.guide)
        self.guide_chunk = np.full((self.num_envs, cfg.horizon), DT_MIN)
        self.sup_target = np.full((self.num_envs, cfg.horizon), self.guess_action, dtype=np.float32)
        self._label_guides: dict[float, BatchSpeedLimitGuide] = {}
        if labels is not None:
            if len(labels) != motions.num_clips:
                from top_core.errors import ConfigError

                raise ConfigError(f"TopEnv: {len(labels)} timing labels for {motions.num_clips} clips")
            self.clip_label = np.asarray(labels, dtype=np.float64)
            for v in np.unique(self.clip_label):
                self._label_guides[float(v)] = BatchSpeedLimitGuide(
                    motions, float(v), cfg.horizon, cfg.lower.control_period
                )
        self.num_obs = 36 + self.latent_dim + 72 + cfg.horizon + 1 + (cfg.horizon if self.guide else 0)
        self.num_critic_obs = self.num_obs + 6
        self._lower_obs, _ = self.lower.observe()
        self.lower.dt[:] = DT_MIN
        self.fall_episodes = 0
        self.episodes = 0

    @property
    def max_ticks(self) -> int:
        return self.lower.max_ticks

    @property
    def ticks(self) -> np.ndarray:
        return self.lower.ticks

    def observe(self):
        lo = self.lower
        q_up, dq_up, z = lo._reference()
        s = lo.state
        q = s[:, lo._qpos0 + lo._qidx]
        dq = s[:, lo._qvel0 + lo._didx]
        pg = projected_gravity_batch(s[:, lo._qpos0 + 3 : lo._qpos0 + 7])
        ang = s[:, lo._qvel0 + 3 : lo._qvel0 + 6]
        # NOTE: s_t leaves out the lower body's last action: the time_optimizer node cannot observe it.
        proprio = lo.obs_builder.proprio(q, dq, pg, ang, np.zeros_like(lo.action))
        goal = np.concatenate(
            [np.tile(IDENTITY_6D, (self.num_envs, 1)), q_up - lo.robot.default_positions[lo._up], 0.1 * dq_up], axis=1
        )
        parts = (
            [goal]
            + ([z] if self.latent_dim else [])
            + [proprio, dt_to_action(self.chunk), dt_to_action(lo.dt)[:, None]]
        )
        if self.guide is not None:  # the chunk this observation's action is a residual over
            self.guide_chunk = self.guide.chunk(lo.clip, lo.playhead)
            parts.append(dt_to_action(self.guide_chunk))
        if self._label_guides:
            self.sup_target = self._label_target(lo.clip, lo.playhead)
        obs = np.concatenate(parts, axis=1).astype(np.float32)
        priv = np.concatenate(
            [
                s[:, lo._qvel0 : lo._qvel0 + 3],
                s[:, lo._qpos0 + 2 : lo._qpos0 + 3],
                (lo.playhead / ((lo.motions.lengths[lo.clip] - 1) * 0.01))[:, None],
                np.abs(q_up - q[:, lo._up]).mean(axis=1, keepdims=True),
                np.linalg.norm(dq_up, axis=1, keepdims=True) * 0.1,
                lo.ticks[:, None] / lo.max_ticks,
            ],
            axis=1,
        ).astype(np.float32)
        return obs, np.concatenate([obs, priv], axis=1)

    def _label_target(self, clips: np.ndarray, playhead: np.ndarray) -> np.ndarray:
        """(num_envs, N) the label's speed-limit chunk as this env's actions: a log-residual over
        the guide's chunk, or absolute without a guide; entries at the original timing sit
        ``LABEL_FLOOR_MARGIN`` inside the saturated side of the mapping."""
        label = np.empty((len(clips), self.horizon))
        per_env = self.clip_label[clips]
        for v, g in self._label_guides.items():
            rows = per_env == v
            if rows.any():
                label[rows] = g.chunk(clips[rows], playhead[rows])
        floor = label <= DT_MIN * (1.0 + 1e-9)
        if self.guide is None:
            a = np.where(floor, -1.0 - LABEL_FLOOR_MARGIN, dt_to_action(label))
        else:
            a = np.log10(label / self.guide_chunk)
            a = np.where(floor, np.log10(DT_MIN / self.guide_chunk) - LABEL_FLOOR_MARGIN, a)
        return np.clip(a, -1.0 - LABEL_FLOOR_MARGIN, 1.0).astype(np.float32)

    def step(self, action: np.ndarray):
        lo = self.lower
        action = np.nan_to_num(np.asarray(action, dtype=np.float64), nan=self.guess_action)
        self.last_chunk = self.chunk
        self.chunk = action_to_dt(action) if self.guide is None else residual_to_dt(action, self.guide_chunk)
        lo.dt[:] = self.blender.push(self.chunk)
        applied = lo.dt.copy()
        leg = self.lower_policy(self._lower_obs)
        self._lower_obs, _, _, done, info = lo.step(leg)
        s = lo.state
        q_up, _, _ = lo._reference()
        x = R.TopRewardInputs(
            dt=applied,
            projected_gravity=projected_gravity_batch(s[:, lo._qpos0 + 3 : lo._qpos0 + 7]),
            base_ang_vel=s[:, lo._qvel0 + 3 : lo._qvel0 + 6],
            upper_q=s[:, lo._qpos0 + lo._qidx[lo._up]],
            upper_target=q_up,
            chunk=self.chunk,
            last_chunk=self.last_chunk,
            fallen=info["fallen"],
            feet_center=info["feet_pos"][:, :, :2].mean(axis=1),
            com=info["com"][:, :2],
        )
        reward, parts = R.compute(x, self.cfg.rewards)
        reward = np.nan_to_num(reward, nan=0.0) * lo.cfg.control_period
        if done.any():
            ids = np.flatnonzero(done)
            self.blender.reset(ids)
            self.chunk[ids] = DT_MIN
            lo.dt[ids] = DT_MIN
            self.episodes += len(ids)
            self.fall_episodes += int(info["fallen"].sum())
        obs, critic = self.observe()
        info = {**info, "dt": applied, "parts": parts}
        return obs, critic, reward.astype(np.float32), done, info

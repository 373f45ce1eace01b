"""Typed configuration of TOP's environment and training."""

from __future__ import annotations

from dataclasses import dataclass, field

from top_policies.lower_body.config import DomainRandomization, LowerBodyEnvConfig, PPOConfig


@dataclass(frozen=True)
class TopRewardWeights:
    """Named TOP reward terms (:mod:`top_policies.top_policy.rewards`, one function each).

    The defaults are the paper's table "REWARDS OF TOP" (gravity projection 2.5, balance
    penalty -1.0, support constraint -5, encourage small dt 5.0, dt smooth -0.1, dt norm 0.1);
    how each expression is read is in rewards.py. The paper has no fall term: a fall ends the
    episode and with it the per-tick rewards (all but the penalties are positive).

    The named alternative ``LEGACY_TOP_REWARDS`` (configs/top_legacy_rewards.yaml; compared in
    docs/top_recipes.md) has the terms time (-(dt -
    0.01) / 0.09), upright, base_ang_vel, tracking, dt_smooth (squared chunk change) and
    termination (-1000 per fall).
    """

    gravity_projection: float = 2.5
    balance_penalty: float = -1.0
    support_constraint: float = -5.0
    small_dt: float = 5.0
    dt_chunk_smooth: float = -0.1
    dt_norm: float = 0.1
    time: float = 0.0
    upright: float = 0.0
    base_ang_vel: float = 0.0
    tracking: float = 0.0
    dt_smooth: float = 0.0
    termination: float = 0.0


LEGACY_TOP_REWARDS = TopRewardWeights(
    gravity_projection=0.0,
    balance_penalty=0.0,
    support_constraint=0.0,
    small_dt=0.0,
    dt_chunk_smooth=0.0,
    dt_norm=0.0,
    time=1.0,
    upright=1.0,
    base_ang_vel=-0.05,
    tracking=0.5,
    dt_smooth=-50.0,
    termination=-1000.0,
)


@dataclass(frozen=True)
class TopEnvConfig:
    # NOTE: no pushes and no torque disturbances while TOP learns. They are unpredictable from
    # the reference, so slowing cannot prevent the falls they cause: with them on, half the
    # episodes fall whatever dt is chosen and nothing rewards slowing (docs/top_recipes.md). The
    # physical randomisation stays on.
    lower: LowerBodyEnvConfig = field(
        default_factory=lambda: LowerBodyEnvConfig(
            randomization=DomainRandomization(push_interval=0.0, disturbance_interval=0.0), episode_length=15.0
        )
    )
    horizon: int = 10  # N, dt predictions per chunk
    guide: str = "original"  # the initial guess: original | speed_limit:<V> (top_policy/guide.py)
    k: float = 0.5  # chunk weights w_i = exp(-k i)
    weight_order: str = "oldest_first"
    rewards: TopRewardWeights = field(default_factory=TopRewardWeights)


@dataclass(frozen=True)
class TopTrainConfig:
    env: TopEnvConfig = field(default_factory=TopEnvConfig)
    ppo: PPOConfig = field(default_factory=lambda: PPOConfig(iterations=600, init_std=0.3, hidden_dims=(256, 256, 128)))
    supervised_coef: float = 0.1  # L_total = supervised_coef * L_sup + rl_coef * L_RL
    rl_coef: float = 0.5
    # L_sup over the chunk: "sum" (the joint NLL of its N entries) or "mean" (per predicted dt,
    # joint / N); what each did in training is in docs/top_recipes.md.
    supervised_reduction: str = "sum"
    # Fall masking of L_sup and its gradient into the std: see top_policy/ppo.py's docstring.
    supervised_masking: str = "episode"
    supervised_std_grad: bool = False
    supervised_replay: int = 30_000  # rows of standing-episode observations kept for L_sup
    # L_sup's target: "" the guide's constant initial guess; else timing-label files (comma-
    # separated, `top label-timing`): per tick, the speed-limit chunk at the clip's label
    supervised_labels: str = ""
    dataset: str = "cache/datasets/M_train"  # one bag folder, or several joined by commas
    encoder: str = "models/vae"
    lower_policy: str = "models/lower_body"

    def __post_init__(self) -> None:
        from top_core.errors import UnknownNameError
        from top_policies.top_policy.guide import parse_guide

        parse_guide(self.env.guide)
        from top_policies.top_policy.ppo import SUPERVISED_MASKINGS, SUPERVISED_REDUCTIONS

        if self.supervised_reduction not in SUPERVISED_REDUCTIONS:
            raise UnknownNameError("supervised_reduction", self.supervised_reduction, SUPERVISED_REDUCTIONS)
        if self.supervised_masking not in SUPERVISED_MASKINGS:
            raise UnknownNameError("supervised_masking", self.supervised_masking, SUPERVISED_MASKINGS)
        if self.supervised_replay < 1:
            from top_core.errors import ConfigError

            raise ConfigError(f"supervised_replay={self.supervised_replay}: need at least 1 row")

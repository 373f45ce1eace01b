"""Typed configuration of TOP's environment and training."""

from __future__ import annotations

from dataclasses import dataclass, field

from top_policies.lower_body.config import DomainRandomization, LowerBodyEnvConfig, PPOConfig


@dataclass(frozen=True)
class TopRewardWeights:
    """Named TOP reward terms (:mod:`top_policies.top_policy.rewards`).

    The paper's TOP reward table could not be retrieved here (only the abstract is reachable).
    The terms follow its stated goals (balance, precision, time efficiency):
    - time: -(dt - 0.01) / 0.09 per tick, so playing at the original speed costs nothing and the
      slowest allowed dt costs 1; a time penalty must be linear in dt, not a log of a vector.
    - upright, base_ang_vel: balance (the paper's E_g).
    - tracking: upper-body joint error against the re-timed target (precision).
    - dt_smooth: change of the predicted chunk between ticks.
    - termination: a fall. -1000 (x 0.02 s per tick: 20 reward units per fall) since the second
      TOP run; at -200 (4 units) a fall cost about as much as playing one episode at dt 0.03, and
      the first run traded stability for speed while it learned: from iteration 100 to 475 its
      training fall rate rose from 0.12 to 0.24-0.27 as the mean dt fell from 0.015 to 0.0118 s.
    """

    time: float = 1.0
    upright: float = 1.0
    base_ang_vel: float = -0.05
    tracking: float = 0.5
    dt_smooth: float = -50.0
    termination: float = -1000.0


@dataclass(frozen=True)
class TopEnvConfig:
    # NOTE: no pushes and no torque disturbances while TOP learns. They are unpredictable from
    # the reference, so slowing cannot prevent the falls they cause; with them on (our first run,
    # models/top_no_prior before this change) half the episodes fell whatever dt was chosen and
    # TOP learned to play everything at dt ~0.011. The physical randomisation stays on.
    lower: LowerBodyEnvConfig = field(default_factory=lambda: LowerBodyEnvConfig(
        randomization=DomainRandomization(push_interval=0.0, disturbance_interval=0.0), episode_length=15.0))
    horizon: int = 10            # N, dt predictions per chunk
    k: float = 0.5               # chunk weights w_i = exp(-k i)
    weight_order: str = "oldest_first"
    rewards: TopRewardWeights = field(default_factory=TopRewardWeights)


@dataclass(frozen=True)
class TopTrainConfig:
    env: TopEnvConfig = field(default_factory=TopEnvConfig)
    ppo: PPOConfig = field(default_factory=lambda: PPOConfig(iterations=600, init_std=0.3, hidden_dims=(256, 256, 128)))
    supervised_coef: float = 0.1     # L_total = supervised_coef * L_sup + rl_coef * L_RL
    rl_coef: float = 0.5
    # L_sup over the chunk: "sum" (the joint NLL of its N entries: the committed TOP models) or
    # "mean" (per predicted dt, joint / N). A third run with "mean" (after run two drifted to dt
    # ~0.012 while its training fall rate rose from 0.23 at iteration 175 to 0.44 at 450) showed
    # the same curve over its first 150 iterations (dt mean 0.016 vs 0.015, fall rate 0.33-0.43)
    # and was stopped there for lack of CPU time; "mean" is kept as an option, not a result.
    supervised_reduction: str = "sum"
    # Fall masking of L_sup and its gradient into the std: see top_policy/ppo.py's docstring.
    # The models before the third TOP run: "rollout" and True.
    supervised_masking: str = "episode"
    supervised_std_grad: bool = False
    supervised_replay: int = 30_000   # rows of standing-episode observations kept for L_sup
    dataset: str = "cache/datasets/M_train"  # one bag folder, or several joined by commas
    encoder: str = "models/vae"
    lower_policy: str = "models/lower_body"

    def __post_init__(self) -> None:
        from top_core.errors import UnknownNameError
        from top_policies.top_policy.ppo import SUPERVISED_MASKINGS, SUPERVISED_REDUCTIONS

        if self.supervised_reduction not in SUPERVISED_REDUCTIONS:
            raise UnknownNameError("supervised_reduction", self.supervised_reduction, SUPERVISED_REDUCTIONS)
        if self.supervised_masking not in SUPERVISED_MASKINGS:
            raise UnknownNameError("supervised_masking", self.supervised_masking, SUPERVISED_MASKINGS)
        if self.supervised_replay < 1:
            from top_core.errors import ConfigError

            raise ConfigError(f"supervised_replay={self.supervised_replay}: need at least 1 row")

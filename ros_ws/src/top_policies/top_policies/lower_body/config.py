"""Typed configuration of the lower-body environment and its PPO training."""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

from top_core.retiming import DT_MAX, DT_MIN


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the named reward terms in :mod:`top_policies.lower_body.rewards`.

    The defaults are the paper's RL reward table ("VAE PARAMETERS AND RL REWARDS"); how each
    expression is read is in rewards.py (the feet-slip weight is read as a penalty, -0.2). The
    paper has no fall term: a fall ends the episode and the per-tick rewards with it.

    The standing terms of legged_gym / unitree_rl_gym, which the committed models/lower_body was
    trained with (docs/lower_recipes.md), are the named alternative ``LEGACY_LOWER_REWARDS``
    (configs/lower_legacy_rewards.yaml).
    """

    lin_vel_xy: float = 3.0
    lin_vel_z: float = -0.8
    ang_vel_xy: float = -0.1
    orientation: float = -1.5
    base_acc: float = 0.2
    stand_still: float = 1.0
    feet_contact: float = 0.5
    feet_contact_slip: float = -0.2
    action_rate: float = -0.2
    action_acc: float = -0.2
    torque: float = -5e-6
    dof_vel: float = -5e-4
    joint_acc: float = -1e-7
    alive: float = 0.0
    base_height: float = 0.0
    upright: float = 0.0
    base_lin_vel: float = 0.0
    base_ang_vel: float = 0.0
    feet_slip: float = 0.0
    feet_air: float = 0.0
    leg_deviation: float = 0.0
    termination: float = 0.0


LEGACY_LOWER_REWARDS = RewardWeights(
    lin_vel_xy=0.0,
    lin_vel_z=0.0,
    ang_vel_xy=0.0,
    orientation=0.0,
    base_acc=0.0,
    stand_still=0.0,
    feet_contact=0.0,
    feet_contact_slip=0.0,
    action_acc=0.0,
    dof_vel=0.0,
    alive=0.5,
    base_height=1.0,
    upright=1.0,
    base_lin_vel=-2.0,
    base_ang_vel=-0.05,
    feet_slip=-1.0,
    feet_air=-1.0,
    leg_deviation=-0.1,
    action_rate=-0.01,
    joint_acc=-2.5e-7,
    torque=-1e-5,
    termination=-200.0,
)


@dataclass(frozen=True)
class DomainRandomization:
    """Ranges sampled at every episode start (uniform): the paper's table "Domain Randomization
    Settings", scaled to the G1 where the paper's value belongs to its own robot (60 kg, 1.65 m,
    6 kg arms; the G1 here: 33.3 kg, 1.32 m, 3.5 kg arms): masses by the mass ratio (0.556),
    hand masses by the arm-mass ratio (0.59), lengths by the height ratio (0.8), torques by mass x
    height (0.44). Unscaled: ratios, friction, delays, noise and velocities. Not modelled: the
    initial base position (+-1 m on a flat floor changes nothing). The paper's payload (-1.0 to
    3.5 kg "+ default") is read as 0 to 3.5 kg at each hand (the G1's hands carry no default
    payload to subtract from); it keeps the 3 kg per hand of the payload test inside the range.
    """

    enabled: bool = True
    friction: tuple[float, float] = (0.35, 1.25)  # scale of the sliding friction
    base_mass_delta: tuple[float, float] = (-2.8, 2.8)  # kg on the pelvis (paper +-5 kg x 0.556)
    com_displacement: float = 0.04  # m, per axis on the torso CoM (paper 0.05 x 0.8)
    link_mass_scale: tuple[float, float] = (0.8, 1.2)
    link_inertia_scale: tuple[float, float] = (0.8, 1.2)
    hand_mass_delta: tuple[float, float] = (-0.3, 0.9)  # kg on each hand (paper -0.5..1.5 x 0.59)
    payload_mass: tuple[float, float] = (0.0, 3.5)  # kg more on each hand (paper -1.0..3.5, see above)
    kp_scale: tuple[float, float] = (0.8, 1.2)
    kd_scale: tuple[float, float] = (0.8, 1.2)
    motor_strength: tuple[float, float] = (0.9, 1.1)  # scale of every actuator's output
    joint_damping: tuple[float, float] = (0.17, 2.2)  # N m s/rad added to every joint (paper 0.3..4.0 x 0.556)
    action_delay: tuple[float, float] = (0.0, 0.010)  # s, leg command latency
    push_interval: float = 5.0  # s between base velocity pushes
    push_velocity: float = 1.0  # m/s, max horizontal push
    push_ang_velocity: float = 0.4  # rad/s, max base angular velocity push (each axis)
    disturbance_interval: float = 8.0  # s between torque disturbances
    disturbance_torque: float = 13.0  # N m on the base (paper 30 x 0.44), for disturbance_duration
    disturbance_duration: float = 0.5
    init_base_tilt: float = 0.03  # rad, initial roll/pitch noise
    init_base_velocity: float = 0.1  # m/s, initial base velocity noise
    obs_noise_q: float = 0.1  # rad
    obs_noise_dq: float = 1.0  # rad/s
    obs_noise_gravity: float = 0.05
    obs_noise_ang_vel: float = 0.1  # rad/s

    def __post_init__(self) -> None:
        from top_core.errors import ConfigError

        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, tuple) and not (len(value) == 2 and value[0] <= value[1]):  # NaN fails
                raise ConfigError(f"randomization.{f.name}={value!r}: expected [low, high] with low <= high")
        if self.payload_mass[0] < 0.0:
            raise ConfigError(
                f"randomization.payload_mass={self.payload_mass!r}: a payload adds mass at the palm "
                "(>= 0 kg); a lighter hand is hand_mass_delta"
            )

    def scaled(self, level: float) -> DomainRandomization:
        """These ranges shrunk towards the nominal model: level 1 is this table, level 0 the
        nominal robot (every range collapses to its nominal value: 1 for scales, 0 for deltas,
        delays, noise and disturbance magnitudes). The intervals between pushes and disturbances
        are not ranges and stay."""
        if not 0.0 <= level <= 1.0:  # NaN fails both
            raise ValueError(f"randomisation level {level!r}: expected a number in [0, 1]")
        if level == 1.0:
            return self
        changes = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in _NOT_RANGES:
                continue
            nominal = _NOMINAL_SCALE if f.name in _SCALE_RANGES else 0.0
            if isinstance(value, tuple):
                changes[f.name] = tuple(nominal + level * (v - nominal) for v in value)
            else:
                changes[f.name] = level * value
        return replace(self, **changes)


# how DomainRandomization.scaled reads each field: the factors whose nominal value is 1, and the
# fields that are not ranges at all (everything else is a delta or a magnitude, nominal 0)
_NOMINAL_SCALE = 1.0
_SCALE_RANGES = frozenset(
    {"friction", "link_mass_scale", "link_inertia_scale", "kp_scale", "kd_scale", "motor_strength"}
)
_NOT_RANGES = frozenset({"enabled", "push_interval", "disturbance_interval", "disturbance_duration"})


@dataclass(frozen=True)
class RandomizationCurriculum:
    """A level in [0, 1] that scales the randomisation ranges (DomainRandomization.scaled): it
    starts at ``initial`` and moves by ``step`` each time ``window`` more episodes have ended,
    up when their fall rate is below ``raise_below``, down when it is above ``lower_above``.
    A policy that starts as a stance which stands only on the nominal model (the stiff hold
    gains) trains under ranges it can survive, and the ranges grow as it learns."""

    enabled: bool = False
    initial: float = 0.0
    step: float = 0.05
    window: int = 256  # ended episodes per decision
    raise_below: float = 0.2
    lower_above: float = 0.5


@dataclass(frozen=True)
class Curriculum:
    """Amplitude curriculum: per-motion factor alpha scales its upper-body targets from default."""

    enabled: bool = True
    initial: float = 0.5
    step_up: float = 0.2  # on success (episode ends without a fall)
    step_down: float = 0.1  # on a fall
    # NOTE: per-clip factors move only when an episode of that clip ends; with 300 clips and a
    # CPU budget of a few thousand episodes, small steps would leave most clips near their start.


@dataclass(frozen=True)
class LowerBodyEnvConfig:
    robot: str = "unitree_g1"
    num_envs: int = 64
    physics_dt: float = 0.005  # s; the graph validates at 0.002
    control_period: float = 0.02  # s (50 Hz policy)
    episode_length: float = 10.0  # s
    # s the robot stands past the clip's last frame before the episode ends (as a timeout, like
    # the evaluator's settle of 0.5 s); negative: the episode runs to episode_length
    end_after_clip: float = -1.0
    random_start: float = 0.7  # episodes start at a random point in the first 70% of the clip
    action_scale: float = 0.25  # rad per unit action
    leg_gains: str = "policy"  # the legs' PD gains: policy (kp/kd, unitree_rl_gym) | hold (the stiff hold gains)
    # top_core.lean under the legs' targets (for a residual over the stiff stance, leg_gains hold):
    # the body leaned about the ankles so the static CoM, with the payload the arms' torques
    # reveal, stays over the feet, as residual+lean+<...> evaluates it
    stance_lean: bool = False
    history: int = 4  # previous proprioceptive frames in the observation
    use_latent: bool = True  # False: the "w/o motion prior" ablation
    dt_range: tuple[float, float] = (DT_MIN, DT_MAX)  # random fixed dt per episode
    threads: int = 2
    seed: int = 0
    rewards: RewardWeights = field(default_factory=RewardWeights)
    randomization: DomainRandomization = field(default_factory=DomainRandomization)
    curriculum: Curriculum = field(default_factory=Curriculum)
    randomization_curriculum: RandomizationCurriculum = field(default_factory=RandomizationCurriculum)

    @property
    def episode_ticks(self) -> int:
        """Control ticks of a full-length episode (its observations: one more, the reset's)."""
        return int(round(self.episode_length / self.control_period))


@dataclass(frozen=True)
class PPOConfig:
    iterations: int = 1500
    num_steps_per_env: int = 24
    save_interval: int = 50
    learning_rate: float = 1e-3
    num_learning_epochs: int = 5
    num_mini_batches: int = 4
    gamma: float = 0.99
    lam: float = 0.95
    entropy_coef: float = 0.005
    clip_param: float = 0.2
    desired_kl: float = 0.01
    init_std: float = 0.5
    hidden_dims: tuple[int, ...] = (256, 128, 64)
    # a fresh run's actor starts at mean action 0 (its output layer zeroed): with the hold gains
    # that is the stiff stance, a policy that already stands, and PPO explores around it
    zero_init_actions: bool = False
    # the first iterations of a fresh run in which only the critic learns: the actor (its mean and
    # its std) stays the initial policy while the value function learns that policy's returns, so
    # the first actor updates follow advantages of a trained critic instead of a random one (with
    # zero_init_actions and the hold gains, the stiff stance is kept until the critic knows it)
    actor_warmup_iterations: int = 0
    # the actor reads its proprio history through an encoder in the spirit of the hybrid internal
    # model (history_encoder.py: a base-velocity estimate and a contrastive embedding) instead of
    # as raw stacked frames; the observation vector, and so the node, stay the same
    history_encoder: bool = False


@dataclass(frozen=True)
class LowerBodyTrainConfig:
    env: LowerBodyEnvConfig = field(default_factory=LowerBodyEnvConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    dataset: str = "cache/datasets/M_train"  # one bag folder, or several joined by commas
    encoder: str = "models/vae"  # VAE model folder (ignored when env.use_latent is false)

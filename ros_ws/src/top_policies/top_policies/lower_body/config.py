"""Typed configuration of the lower-body environment and its PPO training."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the named reward terms in :mod:`top_policies.lower_body.rewards`.

    The paper's RL reward table could not be retrieved (only its abstract is reachable from
    here); these are the standard standing terms of legged_gym / unitree_rl_gym, chosen to
    keep the base upright, still and at height while the legs move smoothly.
    """

    alive: float = 0.5
    base_height: float = 1.0
    upright: float = 1.0
    base_lin_vel: float = -2.0
    base_ang_vel: float = -0.05
    feet_slip: float = -1.0
    feet_air: float = -1.0
    leg_deviation: float = -0.1
    action_rate: float = -0.01
    joint_acc: float = -2.5e-7
    torque: float = -1e-5
    termination: float = -200.0


@dataclass(frozen=True)
class DomainRandomization:
    """Ranges sampled at every episode start (uniform)."""

    enabled: bool = True
    friction: tuple[float, float] = (0.5, 1.25)            # scale of the sliding friction
    base_mass_delta: tuple[float, float] = (-1.0, 3.0)     # kg on the pelvis
    com_displacement: float = 0.03                         # m, uniform per axis on the torso CoM
    link_mass_scale: tuple[float, float] = (0.9, 1.1)
    link_inertia_scale: tuple[float, float] = (0.9, 1.1)
    hand_mass_delta: tuple[float, float] = (0.0, 1.0)      # kg payload on each hand
    kp_scale: tuple[float, float] = (0.9, 1.1)
    kd_scale: tuple[float, float] = (0.9, 1.1)
    motor_strength: tuple[float, float] = (0.9, 1.1)       # scale of every actuator's output
    joint_damping: tuple[float, float] = (0.0, 0.3)        # N m s/rad added to every joint
    action_delay: tuple[float, float] = (0.0, 0.010)       # s, leg command latency
    push_interval: float = 5.0                             # s between base velocity pushes
    push_velocity: float = 0.5                             # m/s, max horizontal push
    disturbance_interval: float = 8.0                      # s between torque disturbances
    disturbance_torque: float = 10.0                       # N m on the base, for disturbance_duration
    disturbance_duration: float = 0.5
    init_base_tilt: float = 0.03                           # rad, initial roll/pitch noise
    init_base_velocity: float = 0.1                        # m/s, initial base velocity noise
    obs_noise_q: float = 0.01                              # rad
    obs_noise_dq: float = 0.5                              # rad/s
    obs_noise_gravity: float = 0.03
    obs_noise_ang_vel: float = 0.1                         # rad/s


@dataclass(frozen=True)
class Curriculum:
    """Amplitude curriculum: per-motion factor alpha scales its upper-body targets from default."""

    enabled: bool = True
    initial: float = 0.5
    step_up: float = 0.2       # on success (episode ends without a fall)
    step_down: float = 0.1     # on a fall
    # NOTE: per-clip factors move only when an episode of that clip ends; with 300 clips and a
    # CPU budget of a few thousand episodes, small steps would leave most clips near their start.


@dataclass(frozen=True)
class LowerBodyEnvConfig:
    robot: str = "unitree_g1"
    num_envs: int = 64
    physics_dt: float = 0.005        # s; the graph validates at 0.002
    control_period: float = 0.02     # s (50 Hz policy)
    episode_length: float = 10.0     # s
    random_start: float = 0.7        # episodes start at a random point in the first 70% of the clip
    action_scale: float = 0.25       # rad per unit action
    history: int = 4                 # previous proprioceptive frames in the observation
    use_latent: bool = True          # False: the "w/o motion prior" ablation
    dt_range: tuple[float, float] = (0.01, 0.1)  # random fixed dt per episode
    threads: int = 2
    seed: int = 0
    rewards: RewardWeights = field(default_factory=RewardWeights)
    randomization: DomainRandomization = field(default_factory=DomainRandomization)
    curriculum: Curriculum = field(default_factory=Curriculum)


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


@dataclass(frozen=True)
class LowerBodyTrainConfig:
    env: LowerBodyEnvConfig = field(default_factory=LowerBodyEnvConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    dataset: str = "cache/datasets/M_train"  # one bag folder, or several joined by commas
    encoder: str = "models/vae"      # VAE model folder (ignored when env.use_latent is false)

env:
  lower:
    robot: unitree_g1
    num_envs: 64
    physics_dt: 0.002
    control_period: 0.02
    episode_length: 60.0
    end_after_clip: -1.0
    random_start: 0.0
    action_scale: 0.25
    leg_gains: hold
    stance_lean: true
    history: 4
    use_latent: true
    dt_range:
    - 0.01
    - 0.1
    threads: 2
    seed: 0
    rewards:
      lin_vel_xy: 3.0
      lin_vel_z: -0.8
      ang_vel_xy: -0.1
      orientation: -1.5
      base_acc: 0.2
      stand_still: 1.0
      feet_contact: 0.5
      feet_contact_slip: -0.2
      action_rate: -0.2
      action_acc: -0.2
      torque: -5.0e-06
      dof_vel: -0.0005
      joint_acc: -1.0e-07
      alive: 0.0
      base_height: 0.0
      upright: 0.0
      base_lin_vel: 0.0
      base_ang_vel: 0.0
      feet_slip: 0.0
      feet_air: 0.0
      leg_deviation: 0.0
      termination: 0.0
    randomization:
      enabled: false
      friction:
      - 0.35
      - 1.25
      base_mass_delta:
      - -2.8
      - 2.8
      com_displacement: 0.04
      link_mass_scale:
      - 0.8
      - 1.2
      link_inertia_scale:
      - 0.8
      - 1.2
      hand_mass_delta:
      - -0.3
      - 0.9
      payload_mass:
      - 0.0
      - 3.5
      kp_scale:
      - 0.8
      - 1.2
      kd_scale:
      - 0.8
      - 1.2
      motor_strength:
      - 0.9
      - 1.1
      joint_damping:
      - 0.17
      - 2.2
      action_delay:
      - 0.0
      - 0.01
      push_interval: 0.0
      push_velocity: 1.0
      push_ang_velocity: 0.4
      disturbance_interval: 0.0
      disturbance_torque: 13.0
      disturbance_duration: 0.5
      init_base_tilt: 0.03
      init_base_velocity: 0.1
      obs_noise_q: 0.1
      obs_noise_dq: 1.0
      obs_noise_gravity: 0.05
      obs_noise_ang_vel: 0.1
    curriculum:
      enabled: false
      initial: 0.5
      step_up: 0.2
      step_down: 0.1
    randomization_curriculum:
      enabled: false
      initial: 0.0
      step: 0.05
      window: 256
      raise_below: 0.2
      lower_above: 0.5
  horizon: 10
  guide: speed_limit:4.0
  k: 0.5
  weight_order: oldest_first
  rewards:
    gravity_projection: 2.5
    balance_penalty: -1.0
    support_constraint: -5.0
    small_dt: 5.0
    dt_chunk_smooth: -0.1
    dt_norm: 0.1
    time: 2.0
    upright: 0.0
    base_ang_vel: 0.0
    tracking: 0.0
    dt_smooth: 0.0
    termination: 0.0
ppo:
  iterations: 500
  num_steps_per_env: 24
  save_interval: 50
  learning_rate: 0.001
  num_learning_epochs: 5
  num_mini_batches: 4
  gamma: 0.99
  lam: 0.95
  entropy_coef: 0.0
  clip_param: 0.2
  desired_kl: 0.01
  init_std: 0.1
  hidden_dims:
  - 256
  - 256
  - 128
  zero_init_actions: true
  actor_warmup_iterations: 0
  history_encoder: false
supervised_coef: 0.1
rl_coef: 0.5
supervised_reduction: sum
supervised_masking: episode
supervised_std_grad: false
supervised_replay: 30000
supervised_labels: ''
dataset: cache/datasets/M_train,cache/datasets/T_train
encoder: models/vae_mtr
lower_policy: models/lower_body_residual

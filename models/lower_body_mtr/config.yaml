env:
  robot: unitree_g1
  num_envs: 64
  physics_dt: 0.005
  control_period: 0.02
  episode_length: 10.0
  random_start: 0.7
  action_scale: 0.25
  leg_gains: policy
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
    action_rate: -0.01
    action_acc: -0.2
    torque: -1.0e-05
    dof_vel: -0.0005
    joint_acc: -2.5e-07
    alive: 0.5
    base_height: 1.0
    upright: 1.0
    base_lin_vel: -2.0
    base_ang_vel: -0.05
    feet_slip: -1.0
    feet_air: -1.0
    leg_deviation: -0.1
    termination: -200.0
  randomization:
    enabled: true
    friction:
    - 0.5
    - 1.25
    base_mass_delta:
    - -1.0
    - 3.0
    com_displacement: 0.03
    link_mass_scale:
    - 0.9
    - 1.1
    link_inertia_scale:
    - 0.9
    - 1.1
    hand_mass_delta:
    - 0.0
    - 1.0
    payload_mass:
    - 0.0
    - 3.5
    kp_scale:
    - 0.9
    - 1.1
    kd_scale:
    - 0.9
    - 1.1
    motor_strength:
    - 0.9
    - 1.1
    joint_damping:
    - 0.0
    - 0.3
    action_delay:
    - 0.0
    - 0.01
    push_interval: 5.0
    push_velocity: 0.3
    push_ang_velocity: 0.4
    disturbance_interval: 8.0
    disturbance_torque: 5.0
    disturbance_duration: 0.5
    init_base_tilt: 0.03
    init_base_velocity: 0.1
    obs_noise_q: 0.01
    obs_noise_dq: 0.5
    obs_noise_gravity: 0.03
    obs_noise_ang_vel: 0.1
  curriculum:
    enabled: false
    initial: 0.8
    step_up: 0.2
    step_down: 0.1
ppo:
  iterations: 4800
  num_steps_per_env: 24
  save_interval: 50
  learning_rate: 0.001
  num_learning_epochs: 5
  num_mini_batches: 4
  gamma: 0.99
  lam: 0.95
  entropy_coef: 0.005
  clip_param: 0.2
  desired_kl: 0.01
  init_std: 0.5
  hidden_dims:
  - 256
  - 128
  - 64
  zero_init_actions: false
dataset: cache/datasets/M_train,cache/datasets/T_train,cache/datasets/R_train
encoder: models/vae_mtr

# Lower body recipe L5 (docs/lower_recipes.md): recipe L3's residual over the stiff stance, resumed
# from its iteration 2,000 (models/lower_body_residual) with one row of the paper's randomisation
# table alone: the payload at each hand (0 to 3.5 kg, DomainRandomization.payload_mass), every
# other range at the nominal model. L4 (the whole table grown by a curriculum) settled at level
# 0.4, where the pushes and the model errors already topple a third of its episodes, so its
# payloads never passed 1.4 kg; the payload test holds 3 kg a hand. The curriculum grows the
# payload from 0 as L4's does (+0.1 of the range per 128 ended episodes under 20 % falls).
#
# Use: copy model_2000.pt, config.yaml, train_log.csv and command.txt of models/lower_body_residual
# into the run folder, then
#   top train lower --out <run> --resume --config configs/lower_residual_payload.yaml --iterations 2500
env:
  randomization:
    enabled: true
    friction: [1.0, 1.0]
    base_mass_delta: [0.0, 0.0]
    com_displacement: 0.0
    link_mass_scale: [1.0, 1.0]
    link_inertia_scale: [1.0, 1.0]
    hand_mass_delta: [0.0, 0.0]
    payload_mass: [0.0, 3.5]
    kp_scale: [1.0, 1.0]
    kd_scale: [1.0, 1.0]
    motor_strength: [1.0, 1.0]
    joint_damping: [0.0, 0.0]
    action_delay: [0.0, 0.0]
    push_velocity: 0.0
    push_ang_velocity: 0.0
    disturbance_torque: 0.0
    init_base_tilt: 0.0
    init_base_velocity: 0.0
    obs_noise_q: 0.0
    obs_noise_dq: 0.0
    obs_noise_gravity: 0.0
    obs_noise_ang_vel: 0.0
  randomization_curriculum:
    enabled: true
    initial: 0.0
    step: 0.1
    window: 128
    raise_below: 0.2
    lower_above: 0.5

# TOP recipe r10 (docs/top_recipes.md): TOP on the no-learning lower body (the legs held at the
# stance on the hold gains: `top train top --lower stiff_stance`), without z, with the paper's
# TOP rewards and loss (as r9) and the speed-limit guide at V = 1.2 rad/s: the stiff-stance
# speed-limit sweep's pick (the fastest V that stood on every one of 16 T_train and 16 M_train
# clips: 100 % in 47.0 s and 15.8 s).
# The lower env's physical randomisation is the one the committed TOP models were trained with
# (the lower body's previous defaults), not the paper's lower-body table: under the paper's
# payload (to 3.5 kg a hand) the stiff stance falls at rest (35 of 16 envs' 10 s episodes fell with
# zero action), falls that no timing prevents; the evaluation runs without randomisation. The
# sliding friction is drawn from [0.9, 1.25] instead of [0.5, 1.25]: with both feet down, stiff
# legs press the feet apart, and on the low-friction draws they slid (6 of 16 envs fell within
# 5 s at zero action with friction the only randomised term; 0 with none randomised).
env:
  guide: speed_limit:1.2
  lower:
    use_latent: false
    randomization:
      friction: [0.9, 1.25]
      base_mass_delta: [-1.0, 3.0]
      com_displacement: 0.03
      link_mass_scale: [0.9, 1.1]
      link_inertia_scale: [0.9, 1.1]
      hand_mass_delta: [0.0, 1.0]
      payload_mass: [0.0, 0.0]
      kp_scale: [0.9, 1.1]
      kd_scale: [0.9, 1.1]
      joint_damping: [0.0, 0.3]
      push_interval: 0.0
      push_ang_velocity: 0.0
      disturbance_interval: 0.0
      obs_noise_q: 0.01
      obs_noise_dq: 0.5
      obs_noise_gravity: 0.03
supervised_coef: 0.1
rl_coef: 0.5
supervised_masking: episode
supervised_std_grad: false

# TOP recipe r11 (docs/top_recipes.md): r10 (configs/top_stiff_guided.yaml, whose settings follow) plus the linear time penalty of the first recipes, -(dt - 0.01) / 0.09 per tick at weight
# 2.0. With the paper's terms alone r10 drifted slower than its guide (training dt mean 0.023 at
# it 100, 0.031 at 625; 16 T_train clips in 50.1 s at it 650 against the guide's 47.0 s, both
# standing on all 16): with dt in seconds the "encourage small dt" term is nearly flat over
# [0.01, 0.1] (its span is 1.0 per tick), the dt-norm term rewards slowing, and a more upright
# robot earns more gravity-projection reward, so nothing pays for speed. The weight makes
# playing at dt 0.02 instead of 0.01 cost 0.22 per tick, about what 0.01 of extra |pg_xy| costs
# in gravity projection near upright.
env:
  guide: speed_limit:1.2
  rewards:
    time: 2.0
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

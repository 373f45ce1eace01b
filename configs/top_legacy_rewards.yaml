# TOP with the reward terms the first TOP models were trained with (before the paper's table
# was available): top_policies.top_policy.config.LEGACY_TOP_REWARDS. Overlay it on a recipe
# (or resume a run saved before the paper terms existed) to keep those terms and nothing else.
env:
  rewards:
    gravity_projection: 0.0
    balance_penalty: 0.0
    support_constraint: 0.0
    small_dt: 0.0
    dt_chunk_smooth: 0.0
    dt_norm: 0.0
    time: 1.0
    upright: 1.0
    base_ang_vel: -0.05
    tracking: 0.5
    dt_smooth: -50.0
    termination: -1000.0

# The lower-body reward terms the committed policies (models/lower_body*) were trained with, before
# the paper's table was available: top_policies.lower_body.config.LEGACY_LOWER_REWARDS. Overlay it
# to train with those terms, or when resuming a run saved before the paper terms existed.
env:
  rewards:
    lin_vel_xy: 0.0
    lin_vel_z: 0.0
    ang_vel_xy: 0.0
    orientation: 0.0
    base_acc: 0.0
    stand_still: 0.0
    feet_contact: 0.0
    feet_contact_slip: 0.0
    action_rate: -0.01
    action_acc: 0.0
    torque: -1.0e-05
    dof_vel: 0.0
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

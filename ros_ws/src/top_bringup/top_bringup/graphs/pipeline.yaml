# The full TOP pipeline on a motion bag, in lockstep: bag -> encoder -> time optimizer ->
# upper-body PD + lower-body policy -> simulated G1. Override per node with --set, e.g.
#   top launch pipeline --controller fixed:0.03 --set bag_player.bag=bags/eval_T
# The time optimizer and the lower body run the default controller (top_bringup.controllers).
name: pipeline
ready_timeout: 120.0
controller: default
nodes:
  - name: sim_bridge
    executable: sim_bridge
    use_sim_time: false
    parameters:
      mode: lockstep
      controller: external
      duration: 0.0
  - name: bag_player
    executable: bag_player
    parameters:
      bag: ${TOP_ROOT}/bags/demo_T
      wait_for_subscribers: 1
  - name: motion_encoder
    executable: motion_encoder
    parameters:
      model_dir: ${TOP_ROOT}/models/vae
  - name: time_optimizer
    executable: time_optimizer
  - name: upper_body_tracker
    executable: upper_body_tracker
  - name: lower_body_policy
    executable: lower_body_policy

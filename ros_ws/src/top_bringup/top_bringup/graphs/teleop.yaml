# A teleoperation session: operator poses -> retargeting -> the same downstream graph that
# replays bags (encoder in live mode, time optimizer bounding the lag, decoupled controller,
# realtime sim), recorded to a bag. Use `top teleop --source file:PATH|udp|keyboard`.
# The control chain runs under SCHED_FIFO where permitted (the sim at 50, encoder, time optimizer and
# both controllers at 40; nice -5 where only that is permitted): on a machine without a core to spare,
# the operator stream and the recorder wait, not the 50 Hz loop (docs/bench_levers.md: p99
# state-to-command latency 15.5 ms with the EventsExecutor alone, about 4-5 ms with SCHED_FIFO).
# The time optimizer and the lower body run the default controller (top_bringup.controllers);
# `top teleop --controller ...` picks another.
name: teleop
ready_timeout: 120.0
controller: default
# every node process: the collector frozen after load and run between callbacks only, no parameter
# services or /rosout (parameters are read at start-up); with SCHED_FIFO below, the sim-measured
# p50 state-to-command latency drops from 6.4 to 4.1 ms (docs/bench_levers.md)
runtime:
  gc: freeze
  ros_services: false
nodes:
  - name: sim_bridge
    executable: sim_bridge
    nice: -5
    rt_priority: 50
    use_sim_time: false
    parameters:
      mode: realtime
      controller: external
  - name: teleop
    executable: teleop
    parameters:
      source: file:${TOP_ROOT}/bags/teleop/fast_wave.npz
      wait_for_subscribers: 1
  - name: motion_encoder
    executable: motion_encoder
    nice: -5
    rt_priority: 40
    parameters:
      model_dir: ${TOP_ROOT}/models/vae
      live_pad_future: true
  - name: time_optimizer
    executable: time_optimizer
    nice: -5
    rt_priority: 40
    parameters:
      max_lag: 1.0
  - name: upper_body_tracker
    executable: upper_body_tracker
    nice: -5
    rt_priority: 40
  - name: lower_body_policy
    executable: lower_body_policy
    nice: -5
    rt_priority: 40
  - name: bag_recorder
    executable: bag_recorder
    required: false
    parameters:
      topics: [/teleop/human_pose, /teleop/status, /reference/motion, /top/target, /sim/status, /sim/stability, /joint_states]
      output: ""

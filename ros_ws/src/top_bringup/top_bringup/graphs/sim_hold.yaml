# The simulator alone, in real time, standing on its built-in hold controller until Ctrl-C: the first thing to run.
name: sim_hold
nodes:
  - name: sim_bridge
    executable: sim_bridge
    use_sim_time: false
    ends_graph: true
    parameters:
      mode: realtime
      controller: hold
      duration: 0.0     # run until stopped; `top demo --sim-only` runs it in lockstep for a set duration

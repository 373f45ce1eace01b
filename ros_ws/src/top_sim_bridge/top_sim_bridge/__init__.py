"""MuJoCo simulated Unitree G1 driver node: 500 Hz PD, lockstep and realtime modes, stability
metrics, watchdog and safety."""

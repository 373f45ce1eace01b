"""Pure algorithms of the TOP stack: robot description, PD law, rotations, stability metrics, re-
timing, typed configs. Never imports rclpy."""

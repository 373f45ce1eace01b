"""Teleoperation: human pose sources (file, UDP JSON, keyboard), retargeting to the G1 upper body,
live MotionFrame publishing."""

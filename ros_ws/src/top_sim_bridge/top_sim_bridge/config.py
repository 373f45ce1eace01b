"""Typed configuration of the simulated robot."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from top_core.config import check_range, whole_ratio


@dataclass(frozen=True)
class RandomizationConfig:
    """Evaluation-time domain randomisation (the paper's table, as ranges). All off by default."""

    seed: int = 0
    friction_range: tuple[float, float] = (1.0, 1.0)  # scale of the floor/foot friction
    base_mass_delta: tuple[float, float] = (0.0, 0.0)  # kg added to the pelvis
    com_displacement: tuple[float, float] = (0.0, 0.0)  # m, uniform on each axis of the torso CoM
    link_mass_scale: tuple[float, float] = (1.0, 1.0)  # scale of every link mass
    motor_strength_scale: tuple[float, float] = (1.0, 1.0)  # scale of the PD torque
    kp_scale: tuple[float, float] = (1.0, 1.0)
    kd_scale: tuple[float, float] = (1.0, 1.0)
    push_interval: float = 0.0  # s between random base pushes (0: off)
    push_velocity: float = 0.0  # m/s, max horizontal push


@dataclass(frozen=True)
class SimConfig:
    robot: str = "unitree_g1"
    timestep: float = 0.002  # s, physics step
    control_period: float = 0.02  # s, state out / commands in (50 Hz)
    controller: Literal["external", "hold"] = "external"
    watchdog_timeout: float = 0.1  # s of sim time without a command for a joint
    stale_mode: Literal["damping", "hold"] = "damping"
    damping_kd: float = 4.0  # N m s/rad in damping mode (kp = 0)
    recovery_time: float = 0.5  # s, ramp from the safe law back to commands
    payload_kg: float = 0.0  # kg at each hand
    fixed_base: bool = False  # pin the base (the evaluation's "Fixed Root" reference)
    randomization: RandomizationConfig = field(default_factory=RandomizationConfig)

    def __post_init__(self) -> None:
        check_range("timestep", self.timestep, 1e-4, 0.01)
        check_range("control_period", self.control_period, self.timestep, 1.0)
        if whole_ratio(self.control_period, self.timestep) is None:
            from top_core.errors import ConfigError

            raise ConfigError(
                f"control_period={self.control_period} must be a whole number of timesteps ({self.timestep})"
            )
        check_range("watchdog_timeout", self.watchdog_timeout, 0.0, 10.0)
        check_range("damping_kd", self.damping_kd, 0.0, 100.0)
        check_range("recovery_time", self.recovery_time, 0.0, 10.0)
        check_range("payload_kg", self.payload_kg, 0.0, 10.0)

    @property
    def substeps(self) -> int:
        return int(round(self.control_period / self.timestep))

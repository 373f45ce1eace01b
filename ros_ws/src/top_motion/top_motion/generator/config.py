"""Settings of the generator: version, splits, and the limits and sizes of generated clips."""

from __future__ import annotations

from dataclasses import dataclass

from top_core.errors import ConfigError
from top_motion.clip import DT, MAX_FRAMES

GENERATOR_VERSION = 1
SPLITS = ("train", "val", "test")


@dataclass(frozen=True)
class GeneratorConfig:
    """Limits and sizes of generated clips (s, rad, m)."""

    min_duration: float = 8.0  # s, target duration drawn from [min, max] per clip
    max_duration: float = 14.99  # s, hard cap (MAX_FRAMES frames)
    limit_margin: float = 0.05  # rad kept from every position limit
    velocity_fraction: float = 0.8  # peak |velocity| <= this * limit
    collision_margin: float = 0.01  # m between robot links at every checked frame
    collision_stride: int = 1  # check every n-th frame for self-collision
    max_attempts: int = 40  # regenerations before giving up on a clip

    def __post_init__(self) -> None:
        limit = (MAX_FRAMES - 1) * DT
        if not (1.0 <= self.min_duration <= self.max_duration <= limit + 1e-9):
            raise ConfigError(
                f"durations: need 1 <= min_duration ({self.min_duration}) <= max_duration "
                f"({self.max_duration}) <= {limit} s"
            )
        if not (0.0 <= self.limit_margin <= 0.3):
            raise ConfigError(f"limit_margin={self.limit_margin} rad: valid range [0, 0.3]")
        if not (0.05 <= self.velocity_fraction <= 1.0):
            raise ConfigError(f"velocity_fraction={self.velocity_fraction}: valid range [0.05, 1]")
        if not (0.0 <= self.collision_margin <= 0.1):
            raise ConfigError(f"collision_margin={self.collision_margin} m: valid range [0, 0.1]")
        if not (1 <= self.collision_stride <= 10):
            raise ConfigError(f"collision_stride={self.collision_stride}: valid range [1, 10]")
        if not (1 <= self.max_attempts <= 1000):
            raise ConfigError(f"max_attempts={self.max_attempts}: valid range [1, 1000]")

"""What a motion set module provides to the generator: its name, one builder per category, and
the speed of the move back to rest that ends each clip."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from top_motion.generator.track import Track

if TYPE_CHECKING:
    from top_motion.generator.motion_generator import MotionGenerator

# builder(generator, rng, track): appends the clip's motion to ``track`` (which starts and ends
# at rest around it), drawing every random number from ``rng``; raises Reject to draw again.
Builder = Callable[["MotionGenerator", np.random.Generator, Track], None]


@dataclass(frozen=True)
class MotionSet:
    name: str  # "M", "T", "R"
    builders: Mapping[str, Builder]  # category -> builder; categories take turns in this order
    return_speed: tuple[float, float]  # rad/s, range of the final move back to rest

    @property
    def categories(self) -> tuple[str, ...]:
        return tuple(self.builders)

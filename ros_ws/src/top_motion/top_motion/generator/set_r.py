"""Set R (training augmentation, never evaluated): keyposes drawn uniformly inside the safe joint
limits (every joint, waist included), joined by minimum-jerk moves at moderate speed with holds
between them.

Category ``random_pose``. It covers the postures a teleoperator can reach that neither M nor T
visits, so that the balance policy has seen them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from top_motion.generator.motion_set import MotionSet
from top_motion.generator.track import Reject, Track

if TYPE_CHECKING:
    from top_motion.generator.motion_generator import MotionGenerator


def random_pose(g: MotionGenerator, rng, track: Track, tries: int = 25) -> None:
    """Uniform keyposes in the safe limits; a keypose whose move collides is drawn again
    (the track only grows by segments that passed their checks)."""
    lo, hi = g.kin.safe_lower, g.kin.safe_upper
    for i in range(12):
        if i > 0 and track.remaining() < 5.0:  # room for the return to rest
            break
        for _ in range(tries):
            q = rng.uniform(lo, hi)
            try:
                track.move(q, float(rng.uniform(1.0, 2.5)), min_time=0.8)
                break
            except Reject:
                continue
        else:
            raise Reject("no collision-free keypose")
        track.hold(rng.uniform(0.3, 1.5))


SET = MotionSet(name="R", builders={"random_pose": random_pose}, return_speed=(1.5, 2.5))

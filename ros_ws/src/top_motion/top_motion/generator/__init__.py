"""Seeded, reproducible generation of upper-body motion clips (waist yaw + both arms, 100 Hz).

Two evaluation sets with different generators, so that T is never a time-scaled copy of M,
and one training-only set, one module each:

- **M** (:mod:`~top_motion.generator.set_m`, manipulation-like, moderate speed): hand targets
  solved by inverse kinematics; ``reach``, ``grasp_place``, ``handover``, ``wipe``, ``pour``.
- **T** (:mod:`~top_motion.generator.set_t`, unseen, harder): joint-space keyposes and rhythmic
  oscillations, faster and larger; ``overhead``, ``conducting``, ``dance``, ``asymmetric_swing``,
  ``sudden_stop``.
- **R** (:mod:`~top_motion.generator.set_r`, training augmentation, never evaluated): uniform
  keyposes inside the safe joint limits; ``random_pose``.

Every clip starts and ends in the rest pose, stays inside the joint limits shrunk by a margin
and below a fraction of the velocity limits, and has no self-collision at any frame (MuJoCo
contacts between robot geoms, base fixed). A clip that fails a check is generated again from
the same random stream, so ``clip(index, seed, split)`` always returns the same clip.

The rest of the package: :mod:`~top_motion.generator.motion_generator` (:class:`MotionGenerator`
and its checks), :mod:`~top_motion.generator.profiles` (time profiles the sets share),
:mod:`~top_motion.generator.track` (a clip under construction, and the position grid of
``POSITION_QUANTUM`` rad with exact velocities that lets the bags compress),
:mod:`~top_motion.generator.config` (:class:`GeneratorConfig`, splits, version) and
:mod:`~top_motion.generator.motion_set` (what a set module provides).
"""

from top_motion.generator.config import GENERATOR_VERSION, SPLITS, GeneratorConfig
from top_motion.generator.motion_generator import CATEGORIES, MOTION_SETS, SETS, MotionGenerator
from top_motion.generator.motion_set import MotionSet
from top_motion.generator.profiles import MIN_JERK_PEAK, envelope, min_jerk, sudden_stop_profile
from top_motion.generator.track import POSITION_QUANTUM, quantize

__all__ = [
    "CATEGORIES",
    "GENERATOR_VERSION",
    "MIN_JERK_PEAK",
    "MOTION_SETS",
    "POSITION_QUANTUM",
    "SETS",
    "SPLITS",
    "GeneratorConfig",
    "MotionGenerator",
    "MotionSet",
    "envelope",
    "min_jerk",
    "quantize",
    "sudden_stop_profile",
]

"""Static-pose sweep: can the controller hold each keypose of a motion set, the reference at rest?

A fall while the reference stands still is a controller failure, not a speed problem (no re-timer
can help), so every keypose the training sets visit is tried on its own:

- **keyposes** of a clip are its rest stretches: every upper-body joint slower than
  ``rest_speed`` (0.05 rad/s) for at least ``min_rest`` (0.2 s), not touching the clip's ends
  (a clip starts and ends at the stance); the pose is the stretch's middle frame.
- **episode**: from the standing pose, a minimum-jerk move of the upper body to the keypose, slow
  enough that no joint exceeds ``ramp_speed`` (0.5 rad/s: quasi-static), then ``hold`` s (5 s) at
  rest, played at the original speed (``fixed:0.01``). Held: no fall until the end.
- **why a fall happened**, per failed pose, to tell authority from training:
  ``outside_support`` when the pose's centre of mass with the legs at the stance lies outside the
  feet (pinocchio, :class:`top_core.centroidal.CentroidalModel`: holding the legs cannot work; the
  legs must lean or crouch); ``torque_limit`` when some leg joint sat at its torque limit on more
  than ``saturation_share`` (5 %) of the ticks before the fall (the gains or limits lack
  authority); ``control`` otherwise (the policy could have held it and did not: training).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from top_core.config import check_range
from top_core.errors import InvalidInputError

FRAME_DT = 0.01  # s between source frames (the evaluation's clips)
SATURATION = 0.98  # |tau| at this share of the limit counts as saturated
REASONS = ("outside_support", "torque_limit", "control")


@dataclass(frozen=True)
class Keypose:
    source_id: str  # the clip it comes from
    time: float  # s into that clip (the rest stretch's middle)
    upper_q: np.ndarray  # (15,) rad, robot upper-joint order


def keyposes(
    clips: Sequence, upper_names: Sequence[str], rest_speed: float = 0.05, min_rest: float = 0.2
) -> list[Keypose]:
    """Every rest stretch of every clip (see the module docstring), in clip and time order."""
    check_range("rest_speed", rest_speed, 1e-6, 10.0)
    check_range("min_rest", min_rest, 0.0, 60.0)
    out = []
    for c in clips:
        names = list(c.joint_names)
        missing = [n for n in upper_names if n not in names]
        if missing:
            raise InvalidInputError(f"clip {c.source_id!r} has no joint(s) {missing}")
        order = [names.index(n) for n in upper_names]
        q, dq = c.positions[:, order], c.velocities[:, order]
        rest = np.abs(dq).max(axis=1) < rest_speed
        n, i = len(rest), 0
        while i < n:
            if not rest[i]:
                i += 1
                continue
            j = i
            while j < n and rest[j]:
                j += 1
            if i > 0 and j < n and (j - i) * c.dt >= min_rest - 1e-9:
                mid = (i + j - 1) // 2
                out.append(Keypose(c.source_id, round(mid * c.dt, 6), q[mid].copy()))
            i = j
    return out


def every_kth(poses: list[Keypose], most: int) -> list[Keypose]:
    """At most ``most`` poses, spread evenly over the list (deterministic; all when most <= 0)."""
    if most <= 0 or len(poses) <= most:
        return list(poses)
    idx = np.linspace(0, len(poses) - 1, most).round().astype(int)
    return [poses[i] for i in idx]


def hold_clip(
    pose: Keypose,
    start_q: np.ndarray,
    upper_names: Sequence[str],
    ramp_speed: float = 0.5,
    hold: float = 5.0,
    min_ramp: float = 1.0,
):
    """The episode's reference: a minimum-jerk move from ``start_q`` to the keypose whose fastest
    joint peaks at ``ramp_speed`` (at least ``min_ramp`` s), then ``hold`` s at rest."""
    from top_motion.clip import Clip

    check_range("ramp_speed", ramp_speed, 1e-3, 10.0)
    check_range("hold", hold, 0.0, 600.0)
    delta = np.asarray(pose.upper_q, dtype=np.float64) - np.asarray(start_q, dtype=np.float64)
    # a minimum-jerk move of length d over T peaks at 1.875 d / T
    ramp = max(min_ramp, 1.875 * float(np.abs(delta).max()) / ramp_speed)
    t = np.arange(0.0, ramp + hold + 1e-9, FRAME_DT)
    s = np.clip(t / ramp, 0.0, 1.0)
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    rate = np.where(t < ramp, (30 * s**2 - 60 * s**3 + 30 * s**4) / ramp, 0.0)
    return Clip(
        source_id=f"static/{pose.source_id}@{pose.time:.2f}",
        category="static_pose",
        joint_names=tuple(upper_names),
        positions=start_q[None] + shape[:, None] * delta[None],
        velocities=rate[:, None] * delta[None],
        metadata={"keypose_of": pose.source_id, "keypose_time": pose.time, "ramp_s": ramp, "hold_s": hold},
        dt=FRAME_DT,
    )


class SaturationMeter:
    """Per control tick (an Evaluator ``on_tick`` hook): whether some leg joint's torque sat at
    its limit. ``share(until)`` is the share of such ticks up to sim time ``until``."""

    def __init__(self, leg_indices: np.ndarray, torque_limits: np.ndarray):
        self._legs = np.asarray(leg_indices)
        self._limit = np.asarray(torque_limits, dtype=np.float64)[self._legs]
        self.t: list[float] = []
        self.saturated: list[bool] = []

    def __call__(self, sim) -> None:
        tau = np.asarray(sim.state().tau, dtype=np.float64)[self._legs]
        self.t.append(sim.time)
        self.saturated.append(bool(np.any(np.abs(tau) >= SATURATION * self._limit)))

    def share(self, until: float | None = None) -> float:
        s = [x for t, x in zip(self.t, self.saturated, strict=True) if until is None or t <= until + 1e-9]
        return float(np.mean(s)) if s else 0.0


def failure_reason(support_margin: float, saturated_share: float, saturation_share: float = 0.05) -> str:
    """Why a pose was not held (one of REASONS; see the module docstring)."""
    if not np.isfinite(support_margin) or support_margin < 0.0:
        return "outside_support"
    if saturated_share > saturation_share:
        return "torque_limit"
    return "control"


def sweep(
    run_episode: Callable,
    poses: Sequence[Keypose],
    start_q: np.ndarray,
    upper_names: Sequence[str],
    support_margin: Callable[[np.ndarray], float],
    meter_factory: Callable[[], SaturationMeter],
    ramp_speed: float = 0.5,
    hold: float = 5.0,
    progress: Callable[[int, dict], None] | None = None,
) -> list[dict]:
    """One row per pose: held, fall time, the CoM's margin to the feet, the saturated share and,
    for a fall, its reason. ``run_episode(clip, on_tick)`` returns the episode log."""
    rows = []
    for i, pose in enumerate(poses):
        clip = hold_clip(pose, start_q, upper_names, ramp_speed, hold)
        meter = meter_factory()
        log = run_episode(clip, meter)
        held = log.fell_at is None and log.completed
        margin = float(support_margin(pose.upper_q))
        sat = meter.share(log.fell_at)
        row = {
            "source_id": pose.source_id,
            "time": pose.time,
            "held": bool(held),
            "fell_at": None if log.fell_at is None else round(log.fell_at, 3),
            "ramp_s": round(clip.metadata["ramp_s"], 3),
            "support_margin_m": round(margin, 4),
            "leg_saturated_share": round(sat, 4),
            "reason": None if held else failure_reason(margin, sat),
        }
        rows.append(row)
        if progress is not None:
            progress(i, row)
    return rows


def summary(rows: Sequence[dict]) -> dict:
    """Held share, counts of each failure reason, and the poses whose CoM is outside the feet."""
    n = len(rows)
    held = sum(r["held"] for r in rows)
    return {
        "poses": n,
        "held": held,
        "held_share": held / n if n else float("nan"),
        "reasons": {k: sum(r["reason"] == k for r in rows) for k in REASONS},
        "outside_support_poses": sum(r["support_margin_m"] < 0.0 for r in rows),
    }

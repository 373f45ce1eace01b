"""The paper's evaluation columns, computed from per-tick episode logs (pure numpy).

Definitions (the paper names its columns but defines only the ZMP / ZML of its "Analysis of
Stability"; the others follow the usual definitions and are stated so results can be compared):
- time cost: seconds of execution per 15 s of source motion (execution_time * 15 / source
  seconds executed). Fixed dt = 0.01 gives 15 s; dt = 0.05 gives 75 s. For an episode that falls,
  the source seconds executed before the fall (sum of control_period * 0.01 / dt) are the
  denominator, so a controller does not look fast by falling early.
- success: the robot did not fall during the clip.
- E_jpe upper: mean absolute joint position error (rad) of the 15 upper joints against the
  re-timed reference target.
- E_eepe / E_eeoe upper: hand position error (m) and orientation error (rad) in the world frame
  against the fixed-root execution of the same re-timed reference (forward kinematics of the
  reference on a pinned base in the initial stance).
- E_g: mean norm of the x-y part of the projected gravity (unitless, = sin(tilt)).
- joint acceleration (rad/s^2) and action rate (rad per tick) of legs and upper body: means of
  |ddq| and |target_t - target_(t-1)|.
- ZML distance d: signed ZMP-to-support-polygon-boundary distance (m, positive inside): mean,
  minimum (the worst margin) and the share of ticks with the ZMP inside the polygon.
Error means count only standing ticks (before a fall).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

SOURCE_REFERENCE_DURATION = 15.0


@dataclass
class EpisodeLog:
    source_id: str
    source_duration: float  # s of source motion in the clip
    control_period: float
    t: list  # sim time per tick
    q: list  # (27,) measured
    target_upper: list  # (15,) re-timed reference
    leg_command: list  # (12,)
    hand_pos: list  # (2, 3) world
    hand_rot: list  # (2, 3, 3) world
    ref_hand_pos: list  # (2, 3) fixed-root execution
    ref_hand_rot: list
    gravity_xy: list  # (2,)
    zml: list  # m (NaN when no ZMP)
    zmp_inside: list
    applied_dt: list
    fell_at: float | None = None  # sim time of the fall
    completed: bool = False
    complete_at: float | None = None  # sim time at which the last source frame was reached
    push_at: float | None = None  # sim time of the push-recovery study's base push (None: none)


@dataclass
class EpisodeMetrics:
    source_id: str
    success: bool
    completed: bool
    time_cost: float
    execution_time: float
    e_jpe_upper: float
    e_eepe_upper: float
    e_eeoe_upper: float
    e_g: float
    acc_lower: float
    acc_upper: float
    action_rate_lower: float
    action_rate_upper: float
    zml_mean: float
    zml_min: float
    zmp_inside_share: float
    dt_mean: float


def _rot_angle(ra: np.ndarray, rb: np.ndarray) -> np.ndarray:
    rel = np.einsum("...ji,...jk->...ik", ra, rb)
    cos = (np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.arccos(np.clip(cos, -1.0, 1.0))


def episode_metrics(log: EpisodeLog, upper_idx: np.ndarray, leg_idx: np.ndarray) -> EpisodeMetrics:
    n = len(log.t)
    stand = n if log.fell_at is None else int(np.searchsorted(np.asarray(log.t), log.fell_at))
    stand = max(stand, 1)
    q = np.asarray(log.q)[:stand]
    tgt = np.asarray(log.target_upper)[:stand]
    cp = log.control_period
    exec_time = log.complete_at if log.complete_at is not None else n * cp
    if log.complete_at is not None:
        progress = log.source_duration
    else:  # source seconds executed: each tick advances cp * 0.01 / dt
        dts = np.asarray(log.applied_dt, dtype=np.float64)
        progress = min(log.source_duration, float(np.sum(cp * 0.01 / dts))) if dts.size else 0.0
    e_jpe = float(np.mean(np.abs(q[:, upper_idx] - tgt)))
    hp = np.asarray(log.hand_pos)[:stand]
    rhp = np.asarray(log.ref_hand_pos)[:stand]
    e_eepe = float(np.mean(np.linalg.norm(hp - rhp, axis=-1)))
    e_eeoe = float(np.mean(_rot_angle(np.asarray(log.hand_rot)[:stand], np.asarray(log.ref_hand_rot)[:stand])))
    g = np.asarray(log.gravity_xy)[:stand]
    e_g = float(np.mean(np.linalg.norm(g, axis=-1)))
    dq = np.diff(q, axis=0) / cp if len(q) > 1 else np.zeros((1, q.shape[1]))
    ddq = np.diff(dq, axis=0) / cp if len(dq) > 1 else np.zeros_like(dq)
    legc = np.asarray(log.leg_command)[:stand]
    ar_l = float(np.mean(np.abs(np.diff(legc, axis=0)))) if len(legc) > 1 else 0.0
    ar_u = float(np.mean(np.abs(np.diff(tgt, axis=0)))) if len(tgt) > 1 else 0.0
    zml = np.asarray(log.zml, dtype=np.float64)[:stand]
    inside = np.asarray(log.zmp_inside, dtype=bool)[:stand]
    finite = zml[np.isfinite(zml)]
    success = log.fell_at is None
    return EpisodeMetrics(
        source_id=log.source_id,
        success=success,
        completed=log.completed,
        time_cost=exec_time * SOURCE_REFERENCE_DURATION / max(progress, 1e-9),
        execution_time=exec_time,
        e_jpe_upper=e_jpe,
        e_eepe_upper=e_eepe,
        e_eeoe_upper=e_eeoe,
        e_g=e_g,
        acc_lower=float(np.mean(np.abs(ddq[:, leg_idx]))),
        acc_upper=float(np.mean(np.abs(ddq[:, upper_idx]))),
        action_rate_lower=ar_l,
        action_rate_upper=ar_u,
        zml_mean=float(finite.mean()) if finite.size else float("nan"),
        zml_min=float(finite.min()) if finite.size else float("nan"),
        zmp_inside_share=float(inside.mean()),
        dt_mean=float(np.mean(log.applied_dt)),
    )


COLUMNS = [
    ("time_cost", "time cost (s)", "{:.1f}"),
    ("success", "success (%)", "{:.1f}"),
    ("e_jpe_upper", "E_jpe upper (rad)", "{:.4f}"),
    ("e_eepe_upper", "E_eepe (m)", "{:.4f}"),
    ("e_eeoe_upper", "E_eeoe (rad)", "{:.4f}"),
    ("e_g", "E_g", "{:.4f}"),
    ("acc_lower", "acc lower", "{:.2f}"),
    ("acc_upper", "acc upper", "{:.2f}"),
    ("action_rate_lower", "act. rate lower", "{:.4f}"),
    ("action_rate_upper", "act. rate upper", "{:.4f}"),
    ("zml_mean", "ZML d mean (m)", "{:.4f}"),
    ("zml_min", "ZML d min (m)", "{:.4f}"),
    ("zmp_inside_share", "ZMP inside (%)", "{:.1f}"),
]


def aggregate(rows: list[EpisodeMetrics]) -> dict:
    """Means over episodes (success and inside shares in percent; zml_min is the worst)."""
    if not rows:
        return {}
    d = [asdict(r) for r in rows]
    out = {}
    for key, _, _ in COLUMNS:
        vals = np.array([float(x[key]) for x in d], dtype=np.float64)
        if key == "zml_min":
            out[key] = float(np.nanmin(vals)) if np.isfinite(vals).any() else float("nan")
        elif key in ("success", "zmp_inside_share"):
            out[key] = float(100.0 * np.nanmean(vals))
        else:
            out[key] = float(np.nanmean(vals))
    out["episodes"] = len(rows)
    out["source_minutes"] = None
    return out


def markdown_table(results: dict[str, dict], title: str = "") -> str:
    head = "| controller | " + " | ".join(c[1] for c in COLUMNS) + " | episodes |"
    sep = "|---" * (len(COLUMNS) + 2) + "|"
    lines = ([f"**{title}**", ""] if title else []) + [head, sep]
    for name, agg in results.items():
        cells = [fmt.format(agg[k]) if agg.get(k) is not None else "" for k, _, fmt in COLUMNS]
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {agg.get('episodes', '')} |")
    return "\n".join(lines)

"""TOP reward terms, one small function each, weighted by TopRewardWeights (see its docstring
for why each term is there). Inputs are (B,) / (B, k) batches; outputs (B,) before weighting.

The paper's terms ("REWARDS OF TOP"), and how each expression is read:
- gravity_projection: exp(-20 |pg_xy|), pg the projected gravity (unit vector, base frame).
- balance_penalty: exp(20 |pg_xy|) - 1. The tilt where the episode ends as a fall (0.7 rad,
  |pg_xy| = 0.64) would give e^13; |pg_xy| is capped at ``BALANCE_CAP`` (0.25, about 14 degrees:
  e^5 - 1 = 147) so one tick before a fall cannot swamp the return.
- support_constraint: written lg(7 (p_feet_centre - p_com_projected)); the literal log10 of a
  distance diverges to -inf (a reward of +inf under the weight -5) as the CoM reaches the feet
  centre, so it is read as log10(1 + 7 d), d = |feet centre xy - CoM xy| (m): 0 when centred,
  rising with d.
- small_dt ("encourage small dt"): sum over the chunk of exp(-dt_i^2 / (2 sigma^2)), sigma =
  0.5, dt_i in seconds: 9.998 for a chunk of ten 0.01 s, 9.80 for ten 0.1 s (x 5.0 = a 1.0
  reward span per tick).
- dt_chunk_smooth ("dt smooth"): sum_i |dt_{i+1} - dt_i| within the predicted chunk.
- dt_norm: |sum_i dt_i| (s). The table gives it weight +0.1, which rewards slowing down; read
  as written. Either sign moves the reward by at most 0.09 per tick, a tenth of small_dt's span.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from top_core.retiming import DT_MAX, DT_MIN
from top_policies.top_policy.config import TopRewardWeights


@dataclass
class TopRewardInputs:
    dt: np.ndarray  # (B,) applied dt (s per source interval)
    projected_gravity: np.ndarray  # (B, 3)
    base_ang_vel: np.ndarray  # (B, 3)
    upper_q: np.ndarray  # (B, 15) measured
    upper_target: np.ndarray  # (B, 15) re-timed reference
    chunk: np.ndarray  # (B, N) predicted this tick
    last_chunk: np.ndarray  # (B, N) predicted last tick
    fallen: np.ndarray  # (B,) bool
    feet_center: np.ndarray | None = None  # (B, 2) mean of the two feet, world xy (m)
    com: np.ndarray | None = None  # (B, 2) whole-body CoM, world xy (m)


BALANCE_CAP = 0.25
SMALL_DT_SIGMA = 0.5


def _tilt(x: TopRewardInputs) -> np.ndarray:
    return np.linalg.norm(x.projected_gravity[:, :2], axis=1)


def gravity_projection(x: TopRewardInputs) -> np.ndarray:
    return np.exp(-20.0 * _tilt(x))


def balance_penalty(x: TopRewardInputs) -> np.ndarray:
    return np.exp(20.0 * np.minimum(_tilt(x), BALANCE_CAP)) - 1.0


def support_constraint(x: TopRewardInputs) -> np.ndarray:
    return np.log10(1.0 + 7.0 * np.linalg.norm(x.feet_center - x.com, axis=1))


def small_dt(x: TopRewardInputs) -> np.ndarray:
    return np.sum(np.exp(-np.square(x.chunk) / (2.0 * SMALL_DT_SIGMA**2)), axis=1)


def dt_chunk_smooth(x: TopRewardInputs) -> np.ndarray:
    return np.sum(np.abs(np.diff(x.chunk, axis=1)), axis=1)


def dt_norm(x: TopRewardInputs) -> np.ndarray:
    return np.abs(np.sum(x.chunk, axis=1))


def time(x: TopRewardInputs) -> np.ndarray:
    """0 at the original speed, -1 at the slowest dt: the price of slowing down."""
    return -(x.dt - DT_MIN) / (DT_MAX - DT_MIN)


def upright(x: TopRewardInputs) -> np.ndarray:
    return np.exp(-np.sum(np.square(x.projected_gravity[:, :2]), axis=1) / 0.01)


def base_ang_vel(x: TopRewardInputs) -> np.ndarray:
    return np.sum(np.square(x.base_ang_vel), axis=1)


def tracking(x: TopRewardInputs) -> np.ndarray:
    return np.exp(-np.mean(np.square(x.upper_q - x.upper_target), axis=1) / 0.01)


def dt_smooth(x: TopRewardInputs) -> np.ndarray:
    return np.mean(np.square(x.chunk - x.last_chunk), axis=1)


def termination(x: TopRewardInputs) -> np.ndarray:
    return x.fallen.astype(np.float64)


TERMS = {f.name: globals()[f.name] for f in fields(TopRewardWeights)}


def compute(x: TopRewardInputs, w: TopRewardWeights) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    parts = {k: getattr(w, k) * fn(x) for k, fn in TERMS.items() if getattr(w, k) != 0.0}
    return np.sum(np.stack(list(parts.values())), axis=0), parts

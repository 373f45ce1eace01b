"""The baselines TOP must beat, as `top report` evaluates them.

- Re-timer sweeps on **training** clips (never the evaluation bags): ``speed_limit:V`` on the
  learned lower body, ``stiff_stance+speed_limit:V`` (no learning anywhere),
  ``residual+speed_limit:V`` (the learned residual over the stiff stance),
  ``residual+lean+speed_limit:V`` (the same with the stance lean, top_core.lean) and
  ``zmp_preview:margin``. Per family the rule below picks an operating point, and that point and
  its grid neighbours are evaluated on the evaluation bags.
- ``oracle_fixed``: per clip, the smallest dt of ``ORACLE_GRID`` whose fixed-dt run stands. It
  sees the outcome (no controller can know it in advance): an upper bound for any constant speed
  per clip. Built from the cached fixed-dt jobs; the grid values without a whole-bag job run only
  on the clips that fell at every smaller dt.
- Dominance: a point dominates another when it stands on at least as many clips in no more time,
  and is strictly better in one of the two.
"""

from __future__ import annotations

import json
import os

SPEED_GRID = (0.5, 0.65, 0.8, 1.0, 1.2, 1.5)
STIFF_SPEED_GRID = (0.65, 0.8, 1.0, 1.2, 1.5)
# the learned residual over the stiff stance stands faster motion (docs/lower_recipes.md, L3)
RESIDUAL_SPEED_GRID = (1.0, 1.5, 2.0, 2.5, 3.0)
# ... and faster still with the stance lean under it (top_core.lean)
LEAN_SPEED_GRID = (2.0, 2.5, 3.0, 4.0, 5.0)
ZMP_MARGINS = (0.02, 0.04, 0.05, 0.06)
FAMILIES = {
    "speed_limit": tuple(f"speed_limit:{v}" for v in SPEED_GRID),
    "stiff_stance+speed_limit": tuple(f"stiff_stance+speed_limit:{v}" for v in STIFF_SPEED_GRID),
    "residual+speed_limit": tuple(f"residual+speed_limit:{v}" for v in RESIDUAL_SPEED_GRID),
    "residual+lean+speed_limit": tuple(f"residual+lean+speed_limit:{v}" for v in LEAN_SPEED_GRID),
    # larger margins are slower: ordered fastest first like the speed grids
    "zmp_preview": tuple(f"zmp_preview:{m}" for m in ZMP_MARGINS),
}
ORACLE_GRID = (0.01, 0.015, 0.02, 0.03, 0.05, 0.07, 0.1)
ORACLE = "oracle_fixed"
SWEEP_TARGET = 95.0  # % of the training clips of T that the picked setting must stand on


def fastest_first(family: str) -> list[str]:
    """The family's settings from the fastest to the slowest (speed limits: high V first)."""
    settings = list(FAMILIES[family])
    return settings if family == "zmp_preview" else settings[::-1]


def pick(family: str, train: dict[str, dict[str, dict]], target: float = SWEEP_TARGET) -> str:
    """The fastest setting of ``family`` that stands on >= ``target`` % of the T training clips
    and on every M training clip; else the one that stands most often on T (then the fastest).

    ``train``: {"T": {text: aggregate}, "M": {text: aggregate}} of the sweep jobs."""
    order = fastest_first(family)
    for text in order:
        if train["T"][text]["success"] >= target and train["M"][text]["success"] >= 100.0:
            return text
    return max(order, key=lambda t: (train["T"][t]["success"], -order.index(t)))


def evaluated_settings(family: str, picked: str) -> list[str]:
    """The picked setting and its grid neighbours (one faster, one slower)."""
    order = fastest_first(family)
    i = order.index(picked)
    return order[max(i - 1, 0) : i + 2]


def dominates(a: dict, b: dict) -> bool:
    """Whether aggregate ``a`` stands on at least as many clips as ``b`` in no more time, and is
    strictly better in one of the two."""
    return (
        a["success"] >= b["success"]
        and a["time_cost"] <= b["time_cost"]
        and (a["success"] > b["success"] or a["time_cost"] < b["time_cost"])
    )


def dominated_by(name: str, results: dict[str, dict]) -> list[str]:
    return [other for other, agg in results.items() if other != name and dominates(agg, results[name])]


def oracle_rows(clips: list, fixed_rows: dict[float, list[dict] | None], run_clip) -> tuple[list[dict], list[float]]:
    """Per clip, the row of the smallest grid dt that stands (or of the largest dt if none does)
    and that dt. ``fixed_rows[dt]``: the rows of a cached whole-bag job of ``fixed:<dt>`` (None:
    not cached); ``run_clip(dt, clip) -> row`` runs one clip at a fixed dt."""
    rows, dts = [], []
    for i, clip in enumerate(clips):
        row = None
        for dt in ORACLE_GRID:
            cached = fixed_rows.get(dt)
            row = cached[i] if cached is not None else run_clip(dt, clip)
            if row["source_id"] != clip.source_id:
                raise ValueError(f"cached fixed:{dt} row {i} is {row['source_id']!r}, expected {clip.source_id!r}")
            if row["success"]:
                break
        rows.append(row)
        dts.append(dt)
    return rows, dts


def load_job(path: str) -> dict | None:
    if not os.path.exists(path):
        return None
    with open(path, encoding="utf-8") as f:
        return json.load(f)

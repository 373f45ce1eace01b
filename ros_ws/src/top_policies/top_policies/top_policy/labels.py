"""Per-clip timing labels for TOP's supervised term: for each training clip, the fastest rung of
a ladder of speed limits V (rad/s, :class:`top_core.retiming.retimers.SpeedLimit`) at which the
clip, played from its first frame in the fast evaluator, stands.

A label is an initial guess that sees the outcome on the *training* clips only: the supervised
term of TOP pulls towards the speed-limit chunk at the clip's label, and TOP must learn from what
it observes (the reference, z, the robot's state) which motions allow which speed. The
evaluation bags are never labelled.

Search: slower is assumed safer, so the highest standing rung is found by bisection from a start
rung (about log2(rungs) runs a clip). A clip that falls at every rung is labelled with the
slowest and flagged ``stood: false``. The top rung may be a limit no joint reaches (e.g. 100
rad/s: the original timing).

File (JSON): ``{"ladder", "lower", "datasets", "clips": {source_id: {"label", "stood",
"trials": {V: stood}}}}``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from top_core.errors import ConfigError

LABELS_FORMAT = "top-timing-labels/1"


@dataclass(frozen=True)
class LabelSearch:
    ladder: tuple[float, ...]  # V, ascending
    start: float  # the rung tried first

    def __post_init__(self) -> None:
        lad = self.ladder
        if len(lad) < 2 or any(not (math.isfinite(v) and 1e-3 <= v <= 100.0) for v in lad):
            raise ConfigError(f"label ladder {list(lad)}: need at least 2 speed limits, each in [0.001, 100] rad/s")
        if any(b <= a for a, b in zip(lad, lad[1:], strict=False)):
            raise ConfigError(f"label ladder {list(lad)}: rungs must be strictly ascending")
        if self.start not in lad:
            raise ConfigError(f"label start {self.start}: not a rung of the ladder {list(lad)}")


def bisect_label(stands, search: LabelSearch) -> tuple[float, bool, dict[float, bool]]:
    """(label V, whether any rung stood, {V: stood} of the rungs tried). ``stands(V)`` runs a
    clip at speed limit V."""
    lad = search.ladder
    lo, hi = -1, len(lad)  # rung lo stands (or none), rung hi falls (or beyond the ladder)
    i = lad.index(search.start)
    trials: dict[float, bool] = {}
    while hi - lo > 1:
        ok = bool(stands(lad[i]))
        trials[lad[i]] = ok
        if ok:
            lo = i
        else:
            hi = i
        i = (lo + hi + 1) // 2 if hi - lo > 1 else i
    return (lad[lo], True, trials) if lo >= 0 else (lad[0], False, trials)


def _worker_label(args):
    clip, search, lower, dirs = args
    ev = _evaluators(search, lower, dirs)
    label, stood, trials = bisect_label(lambda v: ev[v].run_clip(clip).fell_at is None, search)
    return clip.source_id, {"label": label, "stood": stood, "trials": {str(v): ok for v, ok in trials.items()}}


_EVALUATORS: dict = {}


def _evaluators(search: LabelSearch, lower: str, dirs: dict) -> dict:
    """One evaluator per rung, built once per worker process."""
    key = (search.ladder, lower)
    if key not in _EVALUATORS:
        from top_policies.evaluation.runner import ControllerSpec, Evaluator

        prefix = "stiff_stance+" if lower == "stiff_stance" else ""
        _EVALUATORS[key] = {
            v: Evaluator(ControllerSpec.parse(f"{prefix}speed_limit:{v:g}", **dirs)) for v in search.ladder
        }
    return _EVALUATORS[key]


def label_clips(clips, search: LabelSearch, lower: str, dirs: dict, workers: int = 1, progress=None) -> dict:
    """{source_id: {"label", "stood", "trials"}} for every clip, in the clips' order."""
    jobs = [(c, search, lower, dirs) for c in clips]
    out: dict = {}
    if workers <= 1:
        results = map(_worker_label, jobs)
    else:
        import multiprocessing as mp

        pool = mp.get_context("fork").Pool(workers)
        results = pool.imap(_worker_label, jobs)
    try:
        for i, (sid, row) in enumerate(results):
            out[sid] = row
            if progress is not None:
                progress(i, len(jobs), sid, row)
    finally:
        if workers > 1:
            pool.close()
            pool.join()
    return out


def load_labels(path: str, lower: str | None = None) -> dict[str, float]:
    """{source_id: label V} from a labels file; errors name the file and the problem. With
    ``lower`` given, the labels must have been made on that lower body."""
    import json

    if not os.path.isfile(path):
        raise ConfigError(f"timing labels {path!r}: no such file (make one: top label-timing ...)")
    try:
        with open(path, encoding="utf-8") as f:
            doc = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        raise ConfigError(f"timing labels {path!r}: not readable JSON ({e})") from None
    if doc.get("format") != LABELS_FORMAT or not isinstance(doc.get("clips"), dict):
        raise ConfigError(f"timing labels {path!r}: expected format {LABELS_FORMAT!r} with a 'clips' map")
    if lower is not None and doc.get("lower") != lower:
        raise ConfigError(
            f"timing labels {path!r}: made on lower body {doc.get('lower')!r}, this run trains on {lower!r}"
        )
    out = {}
    for sid, row in doc["clips"].items():
        v = row.get("label") if isinstance(row, dict) else None
        if not isinstance(v, int | float) or not (math.isfinite(v) and 1e-3 <= v <= 100.0):
            raise ConfigError(f"timing labels {path!r}: clip {sid!r} has label {v!r}, expected V in [0.001, 100]")
        out[sid] = float(v)
    return out


def labels_for(motions_names: list[str], labels: dict[str, float], path: str) -> list[float]:
    """The label of each training clip, in the motion library's order; a missing clip is an error."""
    missing = [n for n in motions_names if n not in labels]
    if missing:
        raise ConfigError(
            f"timing labels {path!r}: no label for {len(missing)} training clip(s), e.g. {missing[:3]}; "
            "label every bag of the dataset"
        )
    return [labels[n] for n in motions_names]


# ------------------------------------------------------------------ how predictable are labels?
def clip_features(clip, categories: list[str]) -> np.ndarray:
    """What the reference alone says about a clip's difficulty: per joint the peak, 95th
    percentile and mean speed; the peak and 95th-percentile acceleration; the duration; the
    category; the peak summed and differential shoulder speeds of the two arms and the waist's."""
    v = np.asarray(clip.velocities, dtype=np.float64)
    dq = np.abs(v)
    ddq = np.abs(np.diff(v, axis=0)) / 0.01 if len(v) > 1 else np.zeros((1, v.shape[1]))
    left, right = v[:, 1:4], v[:, 8:11]
    parts = [
        dq.max(0),
        np.percentile(dq, 95, axis=0),
        dq.mean(0),
        [ddq.max(), np.percentile(ddq, 95), len(v) * 0.01],
        [clip.category == c for c in categories],
        [np.abs(left + right).max(), np.abs(left - right).max(), dq[:, 0].max()],
    ]
    return np.concatenate([np.ravel(p).astype(np.float64) for p in parts])


def predictability(clips, labels: dict[str, float], ladder: tuple[float, ...], ridge: float = 10.0) -> dict:
    """Leave-one-out ridge regression of each clip's label rung (index in ``ladder``) on
    :func:`clip_features`: how much of the label the reference's statistics explain. For each
    downward offset of the prediction, the share of clips whose predicted rung stands (at or
    below the label) and the mean predicted rung; and the same for every constant rung."""
    cats = sorted({c.category for c in clips})
    x = np.array([clip_features(c, cats) for c in clips])
    x = (x - x.mean(0)) / (x.std(0) + 1e-9)
    y = np.array([ladder.index(labels[c.source_id]) for c in clips], dtype=np.float64)
    n = len(y)
    a_all = np.c_[x, np.ones(n)]
    pred = np.empty(n)
    for i in range(n):
        keep = np.arange(n) != i
        a = a_all[keep]
        w = np.linalg.solve(a.T @ a + ridge * np.eye(a.shape[1]), a.T @ y[keep])
        pred[i] = a_all[i] @ w
    rows = []
    for off in (0.0, 0.5, 1.0):
        p = np.clip(np.floor(pred - off), 0, len(ladder) - 1).astype(int)
        rows.append({"offset": off, "stands": float(np.mean(p <= y)), "mean_rung": float(p.mean())})
    return {
        "clips": n,
        "corr": float(np.corrcoef(pred, y)[0, 1]) if y.std() > 0 else float("nan"),
        "rmse": float(np.sqrt(np.mean((pred - y) ** 2))),
        "label_std": float(y.std()),
        "label_mean_rung": float(y.mean()),
        "predicted": rows,
        "constant": [{"V": v, "stands": float(np.mean(r <= y))} for r, v in enumerate(ladder)],
    }

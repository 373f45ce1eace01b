"""The job cache of `top report`: one job is one controller (a row text) evaluated on the first
clips of one bag, cached as ``<out>/jobs/<tag>_<cache key>.json`` ({"agg", "rows", provenance}).

    jobs = plan_jobs(out, "T", "T", ["top", "fixed:0.01"], bag, clips, all_clips, dirs)
    done = run_jobs(jobs, workers=2)          # {(tag, row text): (aggregate, per-clip rows)}

The cache key covers the clips, the hashes of the policies the controller runs and its resolved
settings, so a retrained policy or a changed default is a new job. The evaluation is per clip and
deterministic, so a job reuses the first rows of a cached job on more clips (``subset_of_cached``)
or runs only the clips after a cached job on its first ones (``Job.prefix``).
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass


@dataclass(frozen=True)
class Job:
    """One (tag, controller) evaluation on the first ``episodes`` clips of ``bag``."""

    tag: str  # cache file prefix and progress label: "T", "sweepT", "T_payload0.5", "kT"
    controller: str  # row text, e.g. "top", "fixed:0.01", "stiff_stance+speed_limit:1.0"
    bag: str  # motion bag whose first clips are evaluated
    episodes: int  # clips evaluated, from the first of ``bag``
    dirs: dict  # model folders (lower_dir, top_dir, encoder_dir), and top_encoder_swap where set
    cache: str  # path of this job's file under <out>/jobs/
    prefix: str | None  # cached job of the same row on the first clips of these, whose rows are reused
    payload_kg: float = 0.0  # mass held at each hand, unknown to every policy
    push_mps: float = 0.0  # one base push per clip (the push-recovery study)

    @property
    def key(self) -> tuple[str, str]:
        """This job's entry in the results of :func:`run_jobs`: (tag, controller)."""
        return self.tag, self.controller


def policy_hash(folder: str) -> str:
    """Hash of a model folder's metadata (policy.json of a policy, metadata.json of the VAE)."""
    for name in ("policy.json", "metadata.json"):
        path = os.path.join(folder, name)
        if os.path.exists(path):
            with open(path, "rb") as f:
                return hashlib.sha256(f.read()).hexdigest()[:16]
    return "missing"


def controller_settings(spec) -> list:
    """The settings that decide what a controller does, the irrelevant ones blanked: the dt of a
    fixed row only, chunk weights only where chunks of more than one dt are blended, and their
    ordering only where k > 0 (at k = 0 every prediction weighs the same)."""
    blends = spec.blends
    out = [
        spec.mode,
        spec.fixed_dt if spec.mode == "fixed" else None,
        spec.horizon if blends else None,
        spec.k if blends else None,
        spec.weight_order if blends and spec.k > 0 else None,
    ]
    # NOTE: the settings of the baseline rows are appended only where they apply, so that the rows
    # without them keep the five-entry list their committed jobs are keyed by
    if spec.uses_retimer:
        out.append(
            {
                "lookahead": spec.lookahead,
                **(
                    {"speed_limit": spec.speed_limit} if spec.mode == "speed_limit" else {"zmp_margin": spec.zmp_margin}
                ),
            }
        )
    if spec.lower != "policy":
        out.append({"lower": spec.lower})
    if spec.lean:
        out.append({"lean": True})
    if spec.top_encoder_swap and spec.uses_top_policy:
        out.append({"top_encoder_swap": True})
    return out


def needed_dirs(spec) -> list[str]:
    """The model folders the controller ``spec`` runs, in key order (lower body, TOP, VAE)."""
    from top_policies.evaluation.runner import top_encoder

    out = [spec.lower_dir] if spec.uses_lower_policy else []
    if spec.uses_top_policy:
        out.append(spec.top_dir)
    if spec.uses_latent and (spec.uses_lower_policy or (spec.uses_top_policy and top_encoder(spec.top_dir))):
        out.append(spec.encoder_dir)
    return out


def same_controller(a: str, b: str) -> bool:
    """Whether two row texts run the same controller: the same models and settings (the default
    k setting is the "top" row; at k = 0 both orderings)."""
    from top_policies.evaluation.runner import ControllerSpec

    sa, sb = ControllerSpec.parse(a), ControllerSpec.parse(b)
    return controller_settings(sa) == controller_settings(sb) and needed_dirs(sa) == needed_dirs(sb)


def missing_models(text: str, dirs: dict) -> list[str]:
    """The model folders row ``text`` needs that hold no trained model."""
    from top_policies.evaluation.runner import ControllerSpec

    spec = ControllerSpec.parse(text, **dirs)
    return [d for d in needed_dirs(spec) if policy_hash(d) == "missing"]


def cache_key(
    set_name: str, text: str, clip_ids: list[str], dirs: dict, payload_kg: float = 0.0, push_mps: float = 0.0
) -> str:
    """The cache key of row ``text`` on the clips ``clip_ids`` of ``set_name`` (20 hex digits).

    NOTE: the committed jobs under docs/results/jobs/ are found by these keys: any change to the
    hashed list (its entries, their order, the JSON encoding) re-runs every job from scratch."""
    from top_policies.evaluation.runner import ControllerSpec

    spec = ControllerSpec.parse(text, **dirs)
    # the resolved settings, not only the row's text: "top" after a change of the default k must
    # not read the jobs run with the old one
    key = [set_name, text, clip_ids, [policy_hash(d) for d in needed_dirs(spec)], controller_settings(spec)]
    if payload_kg:  # nominal jobs are keyed without a payload entry; "palm": the mass at the
        # palm site (jobs keyed by the bare mass had it 0.1 m beyond, see top_core.model)
        key.append(["payload", payload_kg, "palm"])
    if push_mps:  # ... and without a push entry
        key.append(["push", push_mps])
    return hashlib.sha256(json.dumps(key).encode()).hexdigest()[:20]


def job_path(out: str, tag: str, key: str) -> str:
    """The file of the job ``key`` under the report folder ``out``."""
    return os.path.join(out, "jobs", f"{tag}_{key}.json")


def leading_rows(path: str | None, clips: list) -> list[dict]:
    """The rows of the cached job at ``path`` for the first of ``clips`` (at most len(clips)),
    or [] when there is no such job or its first clips are not these clips' first ones."""
    if not path or not os.path.exists(path):
        return []
    with open(path, encoding="utf-8") as f:
        rows = json.load(f)["rows"][: len(clips)]
    if [r["source_id"] for r in rows] != [c.source_id for c in clips[: len(rows)]]:
        return []
    return rows


def write_job(cache: str, clips: list, rows: list[dict], wall_s: float | None, **provenance) -> dict:
    """Aggregate ``rows`` over ``clips`` and write the job atomically; returns the aggregate."""
    from top_bringup.eval_cli import summarise
    from top_policies.evaluation.metrics import EpisodeMetrics
    from top_policies.model_metadata import write_json

    agg = summarise([EpisodeMetrics(**r) for r in rows], clips, wall_s)
    write_json(cache, {"agg": agg, "rows": rows, **provenance}, indent=None)
    return agg


def read_job(cache: str) -> tuple[dict, list[dict]]:
    """(aggregate, per-clip rows) of the cached job file ``cache``."""
    with open(cache, encoding="utf-8") as f:
        d = json.load(f)
    return d["agg"], d["rows"]


def subset_of_cached(full_cache: str, cache: str, clips: list) -> bool:
    """Write the job on the first ``len(clips)`` clips at ``cache`` from the cached job on more
    clips at ``full_cache``, whose first rows are this job's rows; False (nothing written) when
    that job is missing or starts with other clips."""
    rows = leading_rows(full_cache, clips)
    if len(rows) < len(clips):
        return False
    # wall_s not measured per clip; see the whole-bag job
    write_job(cache, clips, rows, None, subset_of=os.path.basename(full_cache))
    return True


def longest_cached_prefix(
    out: str,
    tag: str,
    set_name: str,
    text: str,
    ids: list[str],
    dirs: dict,
    payload_kg: float = 0.0,
    push_mps: float = 0.0,
) -> str | None:
    """Path of the cached job of this row on the longest proper prefix of ``ids``, if any."""
    for n in range(len(ids) - 1, 0, -1):
        path = job_path(out, tag, cache_key(set_name, text, ids[:n], dirs, payload_kg, push_mps))
        if os.path.exists(path):
            return path
    return None


def plan_job(
    out: str,
    tag: str,
    set_name: str,
    text: str,
    bag: str,
    clips: list,
    dirs: dict,
    payload_kg: float = 0.0,
    full_cache: str | None = None,
    push_mps: float = 0.0,
) -> Job:
    """The job of row ``text`` on ``clips`` (the first clips of ``bag``). When it is not cached,
    it is first written from the first rows of the cached job at ``full_cache`` (the same
    controller on at least these clips), where there is one; failing that, its ``prefix`` is the
    cached job on its longest proper prefix of clips."""
    ids = [c.source_id for c in clips]
    cache = job_path(out, tag, cache_key(set_name, text, ids, dirs, payload_kg, push_mps))
    if full_cache and not os.path.exists(cache):
        subset_of_cached(full_cache, cache, clips)
    prefix = (
        None
        if os.path.exists(cache)
        else longest_cached_prefix(out, tag, set_name, text, ids, dirs, payload_kg, push_mps)
    )
    return Job(tag, text, bag, len(ids), dirs, cache, prefix, payload_kg, push_mps)


def plan_jobs(
    out: str,
    tag: str,
    set_name: str,
    texts,
    bag: str,
    clips: list,
    all_clips: list,
    dirs: dict,
    payload_kg: float = 0.0,
    push_mps: float = 0.0,
) -> list[Job]:
    """One job per row text on ``clips`` (the first clips of ``all_clips``, the clips of ``bag``),
    each reusing the job of its row on ``all_clips`` where that one is cached."""
    all_ids = [c.source_id for c in all_clips]
    shorter = len(clips) < len(all_ids)
    return [
        plan_job(
            out,
            tag,
            set_name,
            text,
            bag,
            clips,
            dirs,
            payload_kg,
            full_cache=job_path(out, tag, cache_key(set_name, text, all_ids, dirs, payload_kg, push_mps))
            if shorter
            else None,
            push_mps=push_mps,
        )
        for text in texts
    ]


def run_job(job: Job) -> tuple[dict, list[dict]]:
    """Evaluate ``job`` and cache it; returns (aggregate, per-clip rows). With a cached job on its
    first clips (``job.prefix``), only the remaining clips run."""
    from top_bringup.eval_cli import evaluate
    from top_motion.bag import load_clips

    if os.path.exists(job.cache):  # cached since it was planned (e.g. by another report run)
        return read_job(job.cache)
    clips = load_clips(job.bag)[: job.episodes]
    reused = leading_rows(job.prefix, clips)
    agg, rows = (
        evaluate(
            job.tag, job.controller, clips[len(reused) :], job.dirs, payload_kg=job.payload_kg, push_mps=job.push_mps
        )
        if len(reused) < len(clips)
        else ({}, [])
    )
    rows = reused + rows
    # wall_s: of the clips run here, after the reused ones
    agg = write_job(
        job.cache,
        clips,
        rows,
        agg.get("wall_s"),
        **({"first_rows_from": os.path.basename(job.prefix)} if reused else {}),
    )
    return agg, rows


def run_jobs(jobs: list[Job], workers: int) -> dict:
    """{job.key: (aggregate, rows)}; cached jobs are read back, the others run in a process pool
    of ``workers`` (spawned: each worker imports the simulator afresh)."""
    done, todo = {}, []
    for job in jobs:
        if os.path.exists(job.cache):
            done[job.key] = read_job(job.cache)
            print(f"[report] {job.tag} {job.controller}: cached ({os.path.basename(job.cache)})", flush=True)
        else:
            todo.append(job)
    if todo:
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=max(1, workers), mp_context=ctx) as pool:
            for job, (agg, rows) in zip(todo, pool.map(run_job, todo), strict=True):
                done[job.key] = (agg, rows)
                print(
                    f"[report] {job.tag} {job.controller}: success {agg['success']:.1f} % time cost "
                    f"{agg['time_cost']:.1f} s",
                    flush=True,
                )
    return done

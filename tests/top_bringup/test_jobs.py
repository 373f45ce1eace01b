"""The job cache of `top report`: its keys (which the committed jobs are found by), the reuse of
cached rows on fewer or more clips, and the rows left out for missing models."""

import dataclasses
import json

import numpy as np
import pytest

from top_bringup import jobs
from top_policies.evaluation.metrics import EpisodeMetrics
from top_policies.evaluation.runner import ControllerSpec


class Clip:
    def __init__(self, i: int, seconds: float = 10.0):
        self.source_id = f"T/x/test-{i:04d}"
        self.positions = np.zeros((int(100 * seconds) + 1, 15))


def row(i: int, ok: bool, value: float | None = None) -> dict:
    vals = {f.name: 0.1 * (i + 1) if value is None else value for f in dataclasses.fields(EpisodeMetrics)}
    return {**vals, "source_id": f"T/x/test-{i:04d}", "success": ok, "completed": ok}


def test_the_cache_keys_are_the_ones_the_committed_jobs_are_stored_under():
    # NOTE: a change here re-runs every job of docs/results/jobs/ (hours of CPU): keep the key
    dirs = {"lower_dir": "/nonexistent/lower", "top_dir": "/nonexistent/top", "encoder_dir": "/nonexistent/vae"}
    ids = ["T/x/test-0000", "T/x/test-0001"]
    assert jobs.cache_key("T", "top", ids, dirs) == "372716399510e971fca5"
    # payload jobs: keyed with the mass at the palm (top_core.model); the ones of the mass 0.1 m
    # beyond the palm were keyed by the bare mass and are not read
    assert jobs.cache_key("T", "top", ids, dirs, 0.5) == "3601f00b326a1104254a"
    assert jobs.cache_key("T", "fixed:0.05", ids, dirs) == "a4017ee47bf1ab1646a9"
    assert jobs.cache_key("T", "stiff_stance+speed_limit:1.0", ids, dirs) == "cc19b97b6234dd7b8982"
    assert jobs.cache_key("T", "zmp_preview:0.04", ids, dirs, 0.5) == "1061ec42a0abf9cd273c"


def test_rows_without_trained_models_are_named(tmp_path):
    lower = tmp_path / "lower_body"
    lower.mkdir()
    (lower / "policy.json").write_text("{}")
    dirs = {"lower_dir": str(lower), "top_dir": str(tmp_path / "top"), "encoder_dir": str(tmp_path / "vae")}
    assert jobs.missing_models("fixed_root", dirs) == []
    assert jobs.missing_models("fixed:0.01", dirs) == [str(tmp_path / "vae")]
    assert set(jobs.missing_models("top", dirs)) == {str(tmp_path / "top"), str(tmp_path / "vae")}


def test_baseline_rows_need_only_the_models_they_run(tmp_path):
    dirs = {
        "lower_dir": str(tmp_path / "lower_body"),
        "top_dir": str(tmp_path / "top"),
        "encoder_dir": str(tmp_path / "vae"),
    }
    assert jobs.missing_models("stiff_stance+speed_limit:1.0", dirs) == []  # no learning anywhere
    assert set(jobs.missing_models("speed_limit:1.0", dirs)) == {dirs["lower_dir"], dirs["encoder_dir"]}


def test_a_shorter_job_reuses_the_first_rows_of_a_cached_whole_bag_job(tmp_path):
    full = tmp_path / "full.json"
    full.write_text(json.dumps({"agg": {}, "rows": [row(0, True), row(1, False), row(2, False)]}))
    sub = tmp_path / "sub.json"
    assert jobs.subset_of_cached(str(full), str(sub), [Clip(0), Clip(1)])
    d = json.loads(sub.read_text())
    assert [r["source_id"] for r in d["rows"]] == ["T/x/test-0000", "T/x/test-0001"]
    assert d["agg"]["success"] == pytest.approx(50.0) and d["agg"]["episodes"] == 2
    assert d["agg"]["time_cost"] == pytest.approx((0.1 + 0.2) / 2)
    assert d["agg"]["source_minutes"] == pytest.approx(20.0 / 60.0, abs=0.01)
    assert d["subset_of"] == "full.json"
    # other clips than the cached job's first ones, or no cached job: nothing is written
    assert not jobs.subset_of_cached(str(full), str(tmp_path / "other.json"), [Clip(1)])
    assert not jobs.subset_of_cached(str(tmp_path / "none.json"), str(tmp_path / "x.json"), [Clip(0)])
    assert not (tmp_path / "other.json").exists() and not (tmp_path / "x.json").exists()


def test_a_longer_job_runs_only_the_clips_after_a_cached_job_on_its_first_ones(tmp_path, monkeypatch):
    import top_bringup.eval_cli as eval_cli
    import top_motion.bag as bag

    clips = [Clip(i, seconds=15.0) for i in range(3)]
    evaluated, loads = [], []

    def fake_evaluate(set_name, text, cl, dirs, payload_kg=0.0, push_mps=0.0):
        evaluated.append([c.source_id for c in cl])
        loads.append((payload_kg, push_mps))
        return {"wall_s": 7.0}, [row(int(c.source_id[-4:]), False, 1.0 + int(c.source_id[-4:])) for c in cl]

    monkeypatch.setattr(eval_cli, "evaluate", fake_evaluate)
    monkeypatch.setattr(bag, "load_clips", lambda path: clips)
    prefix = tmp_path / "first2.json"
    prefix.write_text(json.dumps({"agg": {}, "rows": [row(0, True, 1.0), row(1, True, 2.0)]}))
    cache = tmp_path / "all3.json"
    agg, rows = jobs.run_job(jobs.Job("T", "top", "bag", 3, {}, str(cache), str(prefix)))
    assert evaluated == [["T/x/test-0002"]]
    assert [r["source_id"] for r in rows] == ["T/x/test-0000", "T/x/test-0001", "T/x/test-0002"]
    assert agg["success"] == pytest.approx(200 / 3) and agg["episodes"] == 3 and agg["wall_s"] == 7.0
    assert agg["source_minutes"] == pytest.approx(0.75)
    d = json.loads(cache.read_text())
    assert d["first_rows_from"] == "first2.json" and d["rows"] == rows
    # a cached job on other clips is no prefix: everything runs
    prefix.write_text(json.dumps({"agg": {}, "rows": [row(1, True)]}))
    evaluated.clear()
    jobs.run_job(
        jobs.Job("T", "top", "bag", 3, {}, str(tmp_path / "again.json"), str(prefix), payload_kg=1.0, push_mps=0.5)
    )
    assert evaluated == [["T/x/test-0000", "T/x/test-0001", "T/x/test-0002"]]
    assert loads == [(0.0, 0.0), (1.0, 0.5)]  # the job's payload and push reach the evaluation
    # a job cached since it was planned (another report run finished it) is read, not run again
    evaluated.clear()
    assert jobs.run_job(jobs.Job("T", "top", "bag", 3, {}, str(cache), None)) == jobs.read_job(str(cache))
    assert evaluated == []


def test_the_longest_cached_prefix_is_found_by_the_job_keys(tmp_path):
    dirs = {"lower_dir": str(tmp_path / "lower")}
    (tmp_path / "jobs").mkdir()
    ids = [f"T/x/test-{i:04d}" for i in range(5)]
    assert jobs.longest_cached_prefix(str(tmp_path), "T", "T", "fixed:0.01", ids, dirs) is None
    for n in (2, 3):
        (tmp_path / "jobs" / f"T_{jobs.cache_key('T', 'fixed:0.01', ids[:n], dirs)}.json").write_text("{}")
    found = jobs.longest_cached_prefix(str(tmp_path), "T", "T", "fixed:0.01", ids, dirs)
    assert found == jobs.job_path(str(tmp_path), "T", jobs.cache_key("T", "fixed:0.01", ids[:3], dirs))
    assert jobs.longest_cached_prefix(str(tmp_path), "T", "T", "fixed:0.03", ids, dirs) is None  # other row


def test_planned_jobs_start_from_the_cached_whole_bag_job_or_a_cached_prefix(tmp_path):
    dirs = {"lower_dir": str(tmp_path / "lower"), "encoder_dir": str(tmp_path / "vae")}
    (tmp_path / "jobs").mkdir()
    out, all_clips = str(tmp_path), [Clip(i) for i in range(4)]
    all_ids = [c.source_id for c in all_clips]
    whole = jobs.job_path(out, "T", jobs.cache_key("T", "fixed:0.01", all_ids, dirs))
    with open(whole, "w") as f:
        json.dump({"agg": {}, "rows": [row(i, True) for i in range(4)]}, f)
    first = jobs.job_path(out, "T", jobs.cache_key("T", "fixed:0.03", all_ids[:1], dirs))
    with open(first, "w") as f:
        json.dump({"agg": {}, "rows": [row(0, True)]}, f)
    a, b = jobs.plan_jobs(out, "T", "T", ["fixed:0.01", "fixed:0.03"], "bag", all_clips[:2], all_clips, dirs)
    assert a == jobs.Job(
        "T",
        "fixed:0.01",
        "bag",
        2,
        dirs,
        jobs.job_path(out, "T", jobs.cache_key("T", "fixed:0.01", all_ids[:2], dirs)),
        None,
    )
    assert jobs.read_job(a.cache)[1] == [row(0, True), row(1, True)]  # written from the whole-bag job
    assert (b.prefix, b.key) == (first, ("T", "fixed:0.03"))
    done = jobs.run_jobs([a], workers=1)  # cached: read back, nothing runs
    assert list(done) == [("T", "fixed:0.01")] and done[a.key][1] == [row(0, True), row(1, True)]


def test_k_settings_that_run_the_same_controller_are_recognised():
    assert jobs.same_controller("top:k=0.5:oldest_first", "top")  # the node's and evaluator's default
    assert jobs.same_controller("top:k=0.0:newest_first", "top:k=0.0:oldest_first")  # uniform weights
    assert not jobs.same_controller("top:k=0.5:newest_first", "top")
    assert not jobs.same_controller("top:k=0.2:newest_first", "top:k=0.2:oldest_first")
    assert not jobs.same_controller("top:k=0.5", "no_chunk")
    assert not jobs.same_controller("fixed:0.01", "fixed:0.03")


def test_the_job_key_follows_the_resolved_controller_settings(monkeypatch):
    ids, dirs = ["T/x/test-0000"], {"top_dir": "/nonexistent/top"}
    before = jobs.cache_key("T", "top", ids, dirs)
    assert jobs.cache_key("T", "top", ids, dirs) == before  # stable
    fixed, no_chunk = (jobs.cache_key("T", t, ids, dirs) for t in ("fixed:0.01", "no_chunk"))
    parse = ControllerSpec.parse.__func__
    monkeypatch.setattr(
        ControllerSpec, "parse", classmethod(lambda cls, text, **d: dataclasses.replace(parse(cls, text, **d), k=3.0))
    )
    assert jobs.cache_key("T", "top", ids, dirs) != before  # a new default k is a new job
    # ... but not for the rows that blend no chunks
    assert (jobs.cache_key("T", "fixed:0.01", ids, dirs), jobs.cache_key("T", "no_chunk", ids, dirs)) == (
        fixed,
        no_chunk,
    )


def test_a_payload_is_part_of_the_job_key_and_nominal_keys_are_unchanged():
    ids, dirs = ["T/x/test-0000"], {"top_dir": "/nonexistent/top"}
    nominal = jobs.cache_key("T", "fixed:0.05", ids, dirs)
    assert jobs.cache_key("T", "fixed:0.05", ids, dirs, 0.0) == nominal
    loaded = {jobs.cache_key("T", "fixed:0.05", ids, dirs, p) for p in (0.5, 1.0)}
    assert len(loaded) == 2 and nominal not in loaded
    # a push is keyed apart from the nominal job, from each other and from a payload of the same number
    pushed = {jobs.cache_key("T", "fixed:0.05", ids, dirs, push_mps=v) for v in (0.5, 1.0)}
    assert jobs.cache_key("T", "fixed:0.05", ids, dirs, push_mps=0.0) == nominal
    assert len(pushed) == 2 and not pushed & (loaded | {nominal})


def test_baseline_job_keys_leave_the_cached_rows_keys_alone():
    ids, dirs = ["T/x/test-0000"], {}
    keys = {
        t: jobs.cache_key("T", t, ids, dirs)
        for t in (
            "fixed:0.05",
            "stiff_stance+fixed:0.05",
            "speed_limit:0.8",
            "speed_limit:1.0",
            "zmp_preview:0.02",
            "zmp_preview:0.04",
            "stiff_stance+speed_limit:0.8",
        )
    }
    assert len(set(keys.values())) == len(keys)  # every baseline setting is its own job
    # rows without a re-timer or a stiff stance are keyed by the five-entry settings list alone
    assert jobs.controller_settings(ControllerSpec.parse("fixed:0.05")) == ["fixed", 0.05, None, None, None]
    assert jobs.controller_settings(ControllerSpec.parse("top")) == ["top", None, 10, 0.5, "oldest_first"]

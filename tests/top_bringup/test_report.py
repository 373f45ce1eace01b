"""`top report` pieces that decide what the README says: the k choice, the time-series clip, the
README section rewrite, the controller names and jobs of the k study, the baselines' picks. The job
cache itself: test_jobs.py."""

import json
import os

import numpy as np
import pytest

from top_bringup import report
from top_core.errors import ConfigError
from top_policies.evaluation.runner import ControllerSpec


def test_best_k_prefers_success_then_time_cost():
    res = {
        "top:k=0.5:oldest_first": {"success": 90.0, "time_cost": 20.0},
        "top:k=3.0:newest_first": {"success": 95.0, "time_cost": 30.0},
        "top:k=0.2:newest_first": {"success": 95.0, "time_cost": 25.0},
        "fixed:0.01": {"success": 100.0, "time_cost": 15.0},
    }  # not a k row
    assert report.best_k(res) == (0.2, "newest_first")
    assert report.best_k({"top": {"success": 1.0, "time_cost": 1.0}}) is None


def test_timeseries_clip_is_one_that_top_saves():
    per = {
        "fixed:0.01": [{"success": True}, {"success": False}, {"success": False}],
        "top": [{"success": True}, {"success": False}, {"success": True}],
    }
    assert report.pick_timeseries_clip(per) == 2
    assert report.pick_timeseries_clip({"fixed:0.01": [{"success": True}]}) == 0
    # the figure's clip: one TOP saves on T first, then on M, else the first clip of T
    fail, ok = {"success": False}, {"success": True}
    saved_on_m = {"T": {"fixed:0.01": [ok, ok], "top": [ok, ok]}, "M": {"fixed:0.01": [ok, fail], "top": [ok, ok]}}
    assert report.timeseries_clip(saved_on_m, ("M", "T")) == ("M", 1)
    assert report.timeseries_clip({**saved_on_m, "M": saved_on_m["T"]}, ("M", "T")) == ("T", 0)
    assert report.timeseries_clip({}, ()) is None


def test_readme_section_is_replaced_between_the_markers_only(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(f"# Title\nintro\n{report.README_BEGIN}\nold table\n{report.README_END}\nafter\n")
    report.update_readme(str(readme), "new table")
    assert readme.read_text() == f"# Title\nintro\n{report.README_BEGIN}\nnew table\n{report.README_END}\nafter\n"
    bare = tmp_path / "BARE.md"
    bare.write_text("no markers\n")
    with pytest.raises(ValueError, match="markers"):
        report.update_readme(str(bare), "x")
    assert bare.read_text() == "no markers\n"  # untouched


def test_k_study_controller_names():
    dirs = {"lower_dir": "/m/lower_body", "top_dir": "/m/top", "encoder_dir": "/m/vae"}
    s = ControllerSpec.parse("top:k=1.5:newest_first", **dirs)
    assert (s.mode, s.k, s.weight_order, s.horizon) == ("top", 1.5, "newest_first", 10)
    assert ControllerSpec.parse("top:k=0", **dirs).weight_order == "oldest_first"
    for bad in ("top:k=x", "top:k=-1", "top:k=nan", "top:k=1:sideways", "top:0.5"):
        with pytest.raises((ConfigError, ValueError)):
            ControllerSpec.parse(bad, **dirs)


def test_baseline_controller_names():
    dirs = {"lower_dir": "/m/lower_body", "top_dir": "/m/top", "encoder_dir": "/m/vae"}
    s = ControllerSpec.parse("speed_limit:0.8", **dirs)
    assert (s.mode, s.speed_limit, s.uses_retimer, s.blends, s.uses_lower_policy) == (
        "speed_limit",
        0.8,
        True,
        True,
        True,
    )
    z = ControllerSpec.parse("zmp_preview", **dirs)
    assert (z.mode, z.zmp_margin) == ("zmp_preview", 0.02)
    assert ControllerSpec.parse("zmp_preview:0.05", **dirs).zmp_margin == 0.05
    st = ControllerSpec.parse("stiff_stance+speed_limit:1.2", **dirs)
    assert (st.lower, st.mode, st.speed_limit, st.name, st.uses_lower_policy) == (
        "stiff_stance",
        "speed_limit",
        1.2,
        "stiff_stance+speed_limit:1.2",
        False,
    )
    assert ControllerSpec.parse("stiff_stance+fixed:0.05", **dirs).time_optimizer_mode == "fixed"
    st_top = ControllerSpec.parse("stiff_stance+top", **dirs)  # TOP trained on the stiff stance
    # z reaches TOP when its metadata takes it; the stiff legs never read it
    assert (st_top.top_dir, st_top.uses_latent, st_top.uses_lower_policy) == ("/m/top_stiff", True, False)
    # its ablations and k settings sit beside it
    st_k = ControllerSpec.parse("stiff_stance+top:k=0.2:newest_first", **dirs)
    assert (st_k.top_dir, st_k.k, st_k.weight_order, st_k.lower) == (
        "/m/top_stiff",
        0.2,
        "newest_first",
        "stiff_stance",
    )
    st_nc = ControllerSpec.parse("stiff_stance+no_chunk", **dirs)
    assert (st_nc.top_dir, st_nc.horizon, st_nc.mode) == ("/m/top_stiff_no_chunk", 1, "no_chunk")
    st_np = ControllerSpec.parse("stiff_stance+no_prior", **dirs)
    assert (st_np.top_dir, st_np.uses_latent, st_np.uses_lower_policy) == ("/m/top_stiff_no_prior", False, False)
    for bad, why in (
        ("speed_limit:fast", "not a number"),
        ("speed_limit:0", "outside"),
        ("zmp_preview:1", "outside"),
        ("stiff_stance+fixed_root", "pairs with"),
        ("stiff_stance+top:k=x", "not a number|expected top:k"),
        ("fixed:0.5", "outside"),
        ("speed", "is not one of"),
    ):
        with pytest.raises(ConfigError, match=why):
            ControllerSpec.parse(bad, **dirs)


def test_sweep_pick_is_the_fastest_setting_that_stands_and_its_neighbours_are_evaluated():
    from top_bringup import baselines

    fam = "speed_limit"
    t = {
        f"speed_limit:{v}": {"success": s, "time_cost": c}
        for v, s, c in (
            (0.5, 100.0, 90.0),
            (0.65, 100.0, 80.0),
            (0.8, 96.0, 70.0),
            (1.0, 90.0, 60.0),
            (1.2, 80.0, 50.0),
            (1.5, 60.0, 40.0),
        )
    }
    m = {k: {"success": 100.0, "time_cost": 15.0} for k in t}
    assert baselines.pick(fam, {"T": t, "M": m}) == "speed_limit:0.8"
    assert baselines.evaluated_settings(fam, "speed_limit:0.8") == [
        "speed_limit:1.0",
        "speed_limit:0.8",
        "speed_limit:0.65",
    ]
    assert baselines.evaluated_settings(fam, "speed_limit:1.5") == ["speed_limit:1.5", "speed_limit:1.2"]
    m["speed_limit:0.8"] = {"success": 97.0, "time_cost": 20.0}  # M must stand everywhere too
    assert baselines.pick(fam, {"T": t, "M": m}) == "speed_limit:0.65"
    none = {k: {"success": 10.0 * i, "time_cost": 1.0} for i, k in enumerate(baselines.FAMILIES["zmp_preview"])}
    assert baselines.pick("zmp_preview", {"T": none, "M": none}) == "zmp_preview:0.06"  # most successes


def test_dominance_needs_as_many_successes_in_no_more_time():
    from top_bringup import baselines

    res = {
        "a": {"success": 90.0, "time_cost": 50.0},
        "b": {"success": 90.0, "time_cost": 40.0},
        "c": {"success": 95.0, "time_cost": 60.0},
        "d": {"success": 90.0, "time_cost": 50.0},
    }
    assert baselines.dominated_by("a", res) == ["b"]  # d ties a: not a domination
    assert baselines.dominated_by("c", res) == [] and baselines.dominated_by("b", res) == []


def test_the_oracle_takes_the_smallest_standing_dt_per_clip_and_runs_only_what_is_missing():
    from top_bringup import baselines

    class Clip:
        def __init__(self, i):
            self.source_id = f"c{i}"

    clips = [Clip(i) for i in range(3)]
    stands_from = {"c0": 0.01, "c1": 0.02, "c2": 1.0}  # c2 never stands

    def row(dt, c):
        return {"source_id": c.source_id, "success": dt >= stands_from[c.source_id], "time_cost": 1500 * dt}

    ran = []

    def run_clip(dt, c):
        ran.append((dt, c.source_id))
        return row(dt, c)

    cached = {dt: [row(dt, c) for c in clips] for dt in (0.01, 0.03, 0.05)}
    rows, dts = baselines.oracle_rows(clips, {**cached, 0.015: None, 0.02: None, 0.07: None, 0.1: None}, run_clip)
    assert dts == [0.01, 0.02, 0.1] and [r["success"] for r in rows] == [True, True, False]
    assert ran == [(0.015, "c1"), (0.02, "c1"), (0.015, "c2"), (0.02, "c2"), (0.07, "c2"), (0.1, "c2")]
    with pytest.raises(ValueError, match="expected"):
        baselines.oracle_rows(clips[1:], cached, run_clip)  # cached rows of other clips


def test_graph_clips_include_a_top_fall_and_successes():
    rows = [{"success": s} for s in (True, True, True, False, True, False)]
    assert report.graph_clip_indices(rows, 4, 6) == [0, 1, 2, 3]
    rows = [{"success": s} for s in (True, True, True, True, True, False)]
    assert report.graph_clip_indices(rows, 4, 6) == [0, 1, 2, 5]
    assert report.graph_clip_indices([], 2, 6) == [0, 1]  # no TOP row: the first clips


def test_the_robustness_table_sets_each_payload_beside_the_nominal_rows_on_the_same_clips():
    from dataclasses import fields

    from top_policies.evaluation.metrics import EpisodeMetrics

    def row(i, ok):
        vals = {f.name: 1.0 for f in fields(EpisodeMetrics)}
        return {**vals, "source_id": f"T/x/test-{i:04d}", "success": ok, "completed": ok}

    clips = {"T": [object()] * 2}
    per = {"T": {"fixed:0.05": [row(0, True), row(1, True), row(2, False)]}}  # nominal: 3 clips run
    done = {
        ("T_payload0.5", "fixed:0.05"): ({"success": 50.0, "time_cost": 75.0}, []),
        ("T_payload1", "fixed:0.05"): ({"success": 0.0, "time_cost": 20.0}, []),
        ("T_payload3", "fixed:0.05"): ({"success": 0.0, "time_cost": 5.0}, []),
    }
    table = report.robustness_table(["fixed:0.05"], ("T",), clips, done, per)
    assert "| controller | T 0 kg | T 0.5 kg | T 1 kg | T 3 kg |" in table
    # nominal: the first 2 clips only
    assert "| `fixed:0.05` | 100.0 / 1.0 | 50.0 / 75.0 | 0.0 / 20.0 | 0.0 / 5.0 |" in table
    done = {
        ("T_push0.5", "fixed:0.05"): ({"success": 75.0, "time_cost": 75.0}, []),
        ("T_push1", "fixed:0.05"): ({"success": 25.0, "time_cost": 30.0}, []),
    }
    pushes = report.robustness_table(["fixed:0.05"], ("T",), clips, done, per, "push")
    assert pushes.startswith("**Push recovery**")
    assert "| controller | T 0 m/s | T 0.5 m/s | T 1 m/s |" in pushes
    assert "| `fixed:0.05` | 100.0 / 1.0 | 75.0 / 75.0 | 25.0 / 30.0 |" in pushes


def test_the_robustness_rows_are_the_learned_stack_its_rivals_and_the_baseline_picks():
    from top_bringup.controllers import DEFAULT_CONTROLLER

    rows = [
        "fixed:0.01",
        "fixed:0.05",
        "top",
        "stiff_stance+fixed:0.05",
        "speed_limit:0.8",
        "speed_limit:0.65",
        DEFAULT_CONTROLLER,
        "residual+top",
        "residual+lean+top",
        "residual+lean+speed_limit:2.0",
        "residual+lean+speed_limit:5.0",
    ]
    got = report.robustness_rows(
        rows + ["stiff_stance+speed_limit:1.2", "residual+lean+speed_limit:4.0"],
        ["speed_limit:0.65", "stiff_stance+speed_limit:1.2", "zmp_preview:0.06", "residual+lean+speed_limit:5.0"],
    )
    expected = [
        "fixed:0.05",
        "stiff_stance+fixed:0.05",
        "top",
        "residual+top",
        "residual+lean+top",
        DEFAULT_CONTROLLER,
        "residual+lean+speed_limit:2.0",  # the default's timing with the lean (today the default)
        "speed_limit:0.65",
        "residual+lean+speed_limit:5.0",
    ]
    assert got == list(dict.fromkeys(expected))


def test_the_k_study_runs_each_controller_once_and_starts_the_default_from_the_top_row(tmp_path):
    from dataclasses import fields

    from top_bringup import jobs
    from top_policies.evaluation.metrics import EpisodeMetrics

    class Clip:
        def __init__(self, i):
            self.source_id = f"T/x/test-{i:04d}"
            self.positions = np.zeros((1001, 15))

    def row(i):
        return {
            **{f.name: 1.0 for f in fields(EpisodeMetrics)},
            "source_id": f"T/x/test-{i:04d}",
            "success": True,
            "completed": True,
        }

    (tmp_path / "jobs").mkdir()
    out, dirs, clips = str(tmp_path), {"top_dir": str(tmp_path / "top")}, [Clip(i) for i in range(3)]
    top = jobs.job_path(out, "T", jobs.cache_key("T", "top", [c.source_id for c in clips], dirs))
    with open(top, "w") as f:
        json.dump({"agg": {}, "rows": [row(i) for i in range(3)]}, f)
    k_rows = [f"top:k={k}:{o}" for o in report.ORDERS for k in report.K_VALUES]
    plan = report.Plan(out, dirs, ("T",), ["top"], [], {"T": clips}, {"T": clips}, [], 0, "T", k_rows, clips[:2])
    k_jobs, same = report.k_study_jobs(plan)
    assert same == {"top:k=0.0:newest_first": "top:k=0.0:oldest_first"}  # uniform weights either way
    assert [j.controller for j in k_jobs] == [t for t in k_rows if t not in same]
    assert {j.tag for j in k_jobs} == {"kT"} and {j.episodes for j in k_jobs} == {2}
    default = next(j for j in k_jobs if j.controller == "top:k=0.5:oldest_first")
    assert jobs.read_job(default.cache)[1] == [row(0), row(1)]  # the first rows of the "top" job
    assert sum(os.path.exists(j.cache) for j in k_jobs) == 1  # the others are still to run


def test_the_lower_body_table_sets_each_lower_body_at_every_fixed_dt():
    """Rows: the stiff stance, the committed policy and the residual, from the set tables' rows of
    each prefix; a row not run is '-', a lower body with no row at all is left out."""
    dirs = {"lower_dir": "/m/lower_body", "top_dir": "/m/top", "encoder_dir": "/m/vae"}
    plan = report.Plan("/r", dirs, ("T",), [], [], {}, {"T": [object()] * 4}, [], 0, "T", [], [])

    def agg(x):
        return ({"success": x, "time_cost": 1.0}, [])

    done = {
        ("T", "stiff_stance+fixed:0.01"): agg(12.5),
        ("T", "stiff_stance+fixed:0.03"): agg(50.0),
        ("T", "stiff_stance+fixed:0.05"): agg(100.0),
        ("T", "fixed:0.01"): agg(25.0),
        ("T", "fixed:0.05"): agg(75.0),
    }
    table = report.lower_body_table(plan, done)
    assert "| lower body | T dt 0.01 | T dt 0.03 | T dt 0.05 |" in table
    assert "| stiff stance (no learning) | 12.5 | 50.0 | 100.0 |" in table
    assert "| committed policy (" + os.path.relpath("/m/lower_body") + ") | 25.0 | - | 75.0 |" in table
    assert "residual" not in table.split("\n", 1)[1] and "4 clips of T" in table
    done.update({("T", f"residual+fixed:{dt}"): agg(x) for dt, x in ((0.01, 50.0), (0.03, 75.0), (0.05, 100.0))})
    table = report.lower_body_table(plan, done)
    assert f"| residual (`residual+...`, {os.path.relpath('/m/lower_body_residual')}) | 50.0 | 75.0 | 100.0 |" in table


def test_the_lower_body_change_study_runs_top_over_each_trained_change_and_names_the_missing(tmp_path, monkeypatch):
    """Each change of LOWER_CHANGES whose folders hold models becomes jobs of TOP's row over it on
    every clip of each set (its own tag, keyed by the changed models); one left out is named."""
    from dataclasses import fields

    from top_policies.evaluation.metrics import EpisodeMetrics

    root = tmp_path
    for name in ("lower_body_residual", "lower_body_residual_half", "top_residual", "vae_mtr"):
        (root / "models" / name).mkdir(parents=True)
        meta = {"use_latent": True, "config": {"encoder": "models/vae_mtr"}, "latent_dim": 64, "encoder": "vae_mtr"}
        meta["trained_as"] = name  # each folder's hash its own
        (root / "models" / name / ("metadata.json" if name.startswith("vae") else "policy.json")).write_text(
            json.dumps(meta)
        )
    dirs = {k: str(root / "models" / v) for k, v in (("lower_dir", "lower_body"), ("top_dir", "top"))}
    dirs["encoder_dir"] = str(root / "models" / "vae")
    notes: list[str] = []
    changes = report.lower_changes(dirs, notes)
    assert [c[1] for c in changes] == ["lower_half"]
    assert changes[0][2]["lower_dir"] == str(root / "models" / "lower_body_residual_half")
    assert len(notes) == 1 and "E'" in notes[0] and "lower_body_residual_w15" in notes[0]

    class Clip:
        def __init__(self, i):
            self.source_id = f"T/x/test-{i:04d}"

    clips = [Clip(i) for i in range(2)]
    (root / "jobs").mkdir()
    plan = report.Plan(str(root), dirs, ("T",), [], [], {"T": clips}, {"T": clips}, [], 0, "T", [], [], changes=changes)
    monkeypatch.setattr("top_bringup.eval_cli.eval_bag", lambda s: f"/bags/{s}")
    js = report.evaluation_jobs(plan)
    assert [(j.tag, j.controller, j.episodes) for j in js] == [("T_lower_half", report.LOWER_CHANGE_ROW, 2)]
    base = report.jobs.cache_key("T", report.LOWER_CHANGE_ROW, ["T/x/test-0000", "T/x/test-0001"], dirs)
    assert os.path.basename(js[0].cache) != f"T_lower_half_{base}.json"  # keyed by the changed lower body

    def agg(x):
        vals = {f.name: x for f in fields(EpisodeMetrics) if f.name not in ("source_id", "success", "completed")}
        return ({**vals, "success": 100.0 * x, "time_cost": 10 * x, "acc_upper": x, "e_g": x}, [])

    done = {("T", report.LOWER_CHANGE_ROW): agg(0.5), ("T_lower_half", report.LOWER_CHANGE_ROW): agg(0.25)}
    table = report.lower_change_table(plan, done)
    assert "| lower body under TOP | T success % | T time s | T E_jpe upper | T E_g | T E_acc upper |" in table
    assert "| baseline (the committed residual) | 50.0 | 5.0 | 0.5000 | 0.500 | 0.50 |" in table
    assert "| RL with dataset M' (half the training clips) | 25.0 | 2.5 | 0.2500 | 0.250 | 0.25 |" in table

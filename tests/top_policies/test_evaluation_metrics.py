import numpy as np
import pytest

from top_policies.evaluation.metrics import EpisodeLog, aggregate, episode_metrics, markdown_table

UP = np.arange(12, 27)
LEG = np.arange(12)


def log(n=50, fell_at=None, err=0.0, tilt=0.0):
    eye = np.tile(np.eye(3), (2, 1, 1))
    q = np.zeros((n, 27))
    q[:, UP] = err
    return EpisodeLog(
        "x",
        source_duration=0.5,
        control_period=0.02,
        t=list(0.02 * np.arange(1, n + 1)),
        q=list(q),
        target_upper=list(np.zeros((n, 15))),
        leg_command=list(np.zeros((n, 12))),
        hand_pos=list(np.zeros((n, 2, 3)) + [0.0, 0.0, 0.01]),
        hand_rot=[eye] * n,
        ref_hand_pos=list(np.zeros((n, 2, 3))),
        ref_hand_rot=[eye] * n,
        gravity_xy=[np.array([np.sin(tilt), 0.0])] * n,
        zml=[0.05] * n,
        zmp_inside=[True] * n,
        applied_dt=[0.02] * n,
        fell_at=fell_at,
        completed=fell_at is None,
    )


def test_time_cost_is_scaled_to_15_s_of_source():
    m = episode_metrics(log(n=50), UP, LEG)  # 1 s of execution for 0.5 s of source: dt = 0.02
    assert m.execution_time == pytest.approx(1.0) and m.time_cost == pytest.approx(30.0)


def test_time_cost_of_a_fall_is_per_source_second_executed():
    lg = log(n=25, fell_at=0.5)  # fell after 0.5 s at dt 0.02: 0.25 s of the 0.5 s clip executed
    lg.completed = False
    m = episode_metrics(lg, UP, LEG)
    assert not m.success and m.time_cost == pytest.approx(30.0)  # the speed, not the early end


def test_errors_and_stability_columns():
    m = episode_metrics(log(err=0.1, tilt=0.2), UP, LEG)
    assert m.success and m.e_jpe_upper == pytest.approx(0.1)
    assert m.e_eepe_upper == pytest.approx(0.01) and m.e_eeoe_upper == pytest.approx(0.0, abs=1e-6)
    assert m.e_g == pytest.approx(np.sin(0.2))
    assert m.zml_mean == pytest.approx(0.05) and m.zmp_inside_share == 1.0


def test_errors_count_only_standing_ticks():
    lg = log(n=50, fell_at=0.5)
    for i in range(25, 50):
        lg.q[i] = np.full(27, 5.0)  # garbage after the fall
    m = episode_metrics(lg, UP, LEG)
    assert not m.success and m.e_jpe_upper == pytest.approx(0.0)


def test_aggregate_and_table():
    rows = [episode_metrics(log(), UP, LEG), episode_metrics(log(fell_at=0.3), UP, LEG)]
    agg = aggregate(rows)
    assert agg["success"] == pytest.approx(50.0) and agg["episodes"] == 2
    table = markdown_table({"fixed:0.01": agg}, "set M")
    assert "| fixed:0.01 |" in table and "success (%)" in table


def test_time_cost_stops_when_the_last_frame_is_reached():
    lg = log(n=50)
    lg.complete_at = 0.5  # the 0.5 s of settling afterwards do not count
    m = episode_metrics(lg, UP, LEG)
    assert m.execution_time == pytest.approx(0.5) and m.time_cost == pytest.approx(15.0)


def test_controller_names_map_to_their_model_folders():
    from top_core.errors import ConfigError
    from top_policies.evaluation.runner import ControllerSpec

    dirs = {"lower_dir": "/m/lower_body", "top_dir": "/m/top", "encoder_dir": "/m/vae"}
    nc = ControllerSpec.parse("no_chunk", **dirs)
    assert (nc.top_dir, nc.lower_dir, nc.horizon) == ("/m/top_no_chunk", "/m/lower_body", 1)
    npr = ControllerSpec.parse("no_prior", **dirs)
    assert (npr.top_dir, npr.lower_dir, npr.uses_latent) == ("/m/top_no_prior", "/m/lower_body_no_prior", False)
    top = ControllerSpec.parse("top", **dirs)
    assert (top.top_dir, top.horizon, top.uses_latent) == ("/m/top", 10, True)
    assert ControllerSpec.parse("fixed:0.03", **dirs).fixed_dt == 0.03
    custom = ControllerSpec.parse("no_chunk", **{**dirs, "top_dir": "/x/my_top"})
    assert custom.top_dir == "/x/my_top"  # an explicitly named folder is used as given
    with pytest.raises(ConfigError, match="not one of"):
        ControllerSpec.parse("fast", **dirs)


def test_the_stiff_stance_and_the_speed_limit_run_in_the_fast_evaluator():
    """No learning: the legs held at the stance with the hold gains, the reference re-timed by
    the joint speed limit; a fast swing is slowed, and the legs never leave the stance."""
    from top_core.robots import get_robot
    from top_motion.clip import Clip
    from top_policies.evaluation.runner import ControllerSpec, Evaluator

    robot = get_robot()
    t = np.arange(301) * 0.01
    q = np.tile(robot.default_positions[robot.upper_indices], (len(t), 1))
    dq = np.zeros_like(q)
    j = list(robot.upper_joint_names).index("left_shoulder_pitch_joint")
    q[:, j] += 0.8 * np.sin(2 * np.pi * 1.0 * t)
    dq[:, j] = 0.8 * 2 * np.pi * np.cos(2 * np.pi * 1.0 * t)  # up to 5 rad/s
    clip = Clip("test/swing/0", "swing", tuple(robot.upper_joint_names), q, dq)
    logs = {
        text: Evaluator(ControllerSpec.parse(text, lower_dir="", top_dir="", encoder_dir="")).run_clip(clip)
        for text in ("stiff_stance+fixed:0.01", "stiff_stance+speed_limit:1.0")
    }
    fixed, limited = logs["stiff_stance+fixed:0.01"], logs["stiff_stance+speed_limit:1.0"]
    assert max(fixed.applied_dt) == pytest.approx(0.01)
    assert max(limited.applied_dt) > 0.04 and limited.completed  # about 5x slower at the peaks
    legs = np.asarray(limited.leg_command)
    assert legs == pytest.approx(np.tile(robot.default_positions[robot.leg_indices], (len(legs), 1)))


def test_the_push_study_pushes_each_clip_once_the_same_way_for_every_controller():
    from tests.conftest import SynthClip
    from top_core.errors import ConfigError
    from top_policies.evaluation.runner import ControllerSpec, Evaluator, push_of

    t, dv = push_of("T/x/test-0003", 6.0, 1.0)
    assert 1.0 <= t <= 6.0 and dv[2] == 0.0 and np.linalg.norm(dv) == pytest.approx(1.0)
    assert push_of("T/x/test-0003", 6.0, 1.0)[0] == t  # drawn from the clip's id
    assert push_of("T/x/test-0004", 6.0, 1.0)[0] != t
    clip = SynthClip(3, frames=250, amp=0.05)
    logs = {}
    for v in (0.0, 0.3):
        ev = Evaluator(ControllerSpec.parse("stiff_stance+fixed:0.01"), push_mps=v)
        logs[v] = ev.run_clip(clip, max_time=4.0)
    t_push, _ = push_of(clip.source_id, 2.49, 0.3)
    assert logs[0.0].push_at is None
    assert logs[0.3].push_at == pytest.approx(t_push, abs=0.021)  # at the first tick past the drawn time
    i = int(np.searchsorted(logs[0.3].t, logs[0.3].push_at)) + 1
    moved = np.linalg.norm(np.asarray(logs[0.3].gravity_xy[i : i + 25]) - np.asarray(logs[0.0].gravity_xy[i : i + 25]))
    assert moved > 1e-3  # the push tilts the robot where the unpushed run does not
    with pytest.raises(ConfigError, match="push 9.0 m/s"):
        Evaluator(ControllerSpec.parse("fixed:0.01"), push_mps=9.0)


def test_the_evaluator_refuses_a_lower_body_fed_another_encoders_z():
    """models/lower_body_residual was trained on z of models/vae_mtr: run with models/vae it is
    refused by name (the wrong z would only degrade it silently); with its own encoder it runs."""
    import os

    from top_core.errors import ModelMetadataError
    from top_policies.evaluation.runner import ControllerSpec, Evaluator

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    dirs = {"lower_dir": f"{root}/models/lower_body_residual", "top_dir": f"{root}/models/top"}
    with pytest.raises(ModelMetadataError, match=r"the lower body was trained on z of encoder \w+ \(models/vae_mtr\)"):
        Evaluator(ControllerSpec.parse("fixed:0.05", encoder_dir=f"{root}/models/vae", **dirs))
    ev = Evaluator(ControllerSpec.parse("fixed:0.05", encoder_dir=f"{root}/models/vae_mtr", **dirs))
    assert ev.controller.runtime.leg_gains == "hold" and ev.encoder is not None


def test_residual_controllers_run_the_residual_lower_body_on_its_own_encoder(tmp_path):
    """residual+<re-timer, top or an ablation>: models/lower_body_residual beside the default lower
    body, the encoder named in its policy.json (vae_mtr) in place of the default one,
    models/top_residual for its TOP, the ablations' folders beside them; other pairings are
    refused by name."""
    import json
    import os

    from top_core.errors import ConfigError
    from top_policies.evaluation.runner import ControllerSpec

    lower = tmp_path / "lower_body_residual"
    lower.mkdir()
    (lower / "policy.json").write_text(json.dumps({"use_latent": True, "config": {"encoder": "models/vae_mtr"}}))
    dirs = {
        "lower_dir": str(tmp_path / "lower_body"),
        "top_dir": str(tmp_path / "top"),
        "encoder_dir": str(tmp_path / "vae"),
    }
    s = ControllerSpec.parse("residual+speed_limit:2.0", **dirs)
    assert (s.name, s.mode, s.speed_limit, s.lower) == ("residual+speed_limit:2.0", "speed_limit", 2.0, "policy")
    assert s.lower_dir == str(lower) and s.encoder_dir == str(tmp_path / "vae_mtr")
    assert ControllerSpec.parse("residual+top:k=0.2", **dirs).top_dir == str(tmp_path / "top_residual")
    # an explicit encoder stays; a residual without z leaves the default
    assert ControllerSpec.parse("residual+fixed:0.01", **{**dirs, "encoder_dir": "/x/enc"}).encoder_dir == "/x/enc"
    (lower / "policy.json").write_text(json.dumps({"use_latent": False, "config": {"encoder": "models/vae_mtr"}}))
    assert ControllerSpec.parse("residual+fixed:0.01", **dirs).encoder_dir == str(tmp_path / "vae")
    # the ablations: both learned parts without z, and TOP with N = 1 on the residual with z
    (lower / "policy.json").write_text(json.dumps({"use_latent": True, "config": {"encoder": "models/vae_mtr"}}))
    s = ControllerSpec.parse("residual+no_prior", **dirs)
    assert (s.mode, s.uses_latent) == ("no_prior", False)
    assert (os.path.basename(s.lower_dir), os.path.basename(s.top_dir)) == (
        "lower_body_residual_no_prior",
        "top_residual_no_prior",
    )
    s = ControllerSpec.parse("residual+no_chunk", **dirs)
    assert (s.mode, s.horizon, s.lower_dir, s.encoder_dir) == ("no_chunk", 1, str(lower), str(tmp_path / "vae_mtr"))
    assert os.path.basename(s.top_dir) == "top_residual_no_chunk"
    for bad in (
        "residual+stiff_stance+fixed:0.01",
        "residual+fixed_root",
        "residual+residual+top",
    ):
        with pytest.raises(ConfigError, match="residual pairs with fixed"):
            ControllerSpec.parse(bad, **dirs)
    assert os.path.basename(ControllerSpec.parse("residual+zmp_preview", **dirs).lower_dir) == "lower_body_residual"


def test_an_encoder_swap_feeds_top_another_encoders_z_only_when_asked():
    """TOP on a z it was not trained on is refused, unless the spec asks for the paper's encoder
    swap (top_encoder_swap); the swap still checks the z width."""
    import os
    from dataclasses import replace

    from tests.conftest import SynthClip
    from top_core.errors import ModelMetadataError
    from top_policies.evaluation.runner import ControllerSpec, Evaluator

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    spec = ControllerSpec(
        "top", "top", lower="stiff_stance", top_dir=f"{root}/models/top_residual", encoder_dir=f"{root}/models/vae"
    )
    with pytest.raises(ModelMetadataError, match=r"TOP was trained on z of encoder \w+ \(vae_mtr\)"):
        Evaluator(spec)
    ev = Evaluator(replace(spec, top_encoder_swap=True))
    assert ev.encoder.id != ev.top.encoder_id and ev.encoder.latent_dim == ev.top.latent_dim
    log = ev.run_clip(SynthClip(3, frames=60, amp=0.05), max_time=1.0)
    assert log.applied_dt and all(0.01 - 1e-9 <= dt <= 0.1 + 1e-9 for dt in log.applied_dt)


def test_the_stance_lean_parses_under_the_residual_and_the_stiff_stance_only(tmp_path):
    """``<residual|stiff_stance>+lean+<what that lower body pairs with>``: the same spec as without
    the lean, lean on, the row's own name; the lean elsewhere, or twice, is refused by name."""
    import json
    from dataclasses import replace

    from top_core.errors import ConfigError
    from top_policies.evaluation.runner import ControllerSpec

    lower = tmp_path / "lower_body_residual"
    lower.mkdir()
    (lower / "policy.json").write_text(json.dumps({"use_latent": True, "config": {"encoder": "models/vae_mtr"}}))
    dirs = {"lower_dir": str(tmp_path / "lower_body"), "top_dir": str(tmp_path / "top"), "encoder_dir": "x"}
    for base in ("residual+top", "residual+speed_limit:3.0", "stiff_stance+fixed:0.01", "stiff_stance+top"):
        plain = ControllerSpec.parse(base, **dirs)
        head, rest = base.split("+", 1)
        leaned = ControllerSpec.parse(f"{head}+lean+{rest}", **dirs)
        assert leaned.lean and not plain.lean and leaned.name == f"{head}+lean+{rest}"
        # a TOP under the lean is the one trained over it (its folder + "_lean")
        top_dir = plain.top_dir + "_lean" if plain.uses_top_policy else plain.top_dir
        assert leaned == replace(plain, lean=True, name=leaned.name, top_dir=top_dir)
    for bad, why in (
        ("lean+top", "stance-holding lower body"),
        ("residual+lean+lean+top", "once"),
        ("residual+lean+stiff_stance+top", "once"),
        ("residual+lean+fixed_root", "residual pairs with"),
    ):
        with pytest.raises(ConfigError, match=why):
            ControllerSpec.parse(bad, **dirs)


def test_the_stance_lean_holds_a_reach_with_3_kg_a_hand_that_the_residual_alone_drops():
    """Set M's first reach clip with 3 kg at each palm, the default's timing: the residual alone
    falls (its static CoM leaves the feet), with the stance lean it stands, having read the
    payload off the arms' torques and leaned back."""
    from tests.conftest import ROOT
    from top_motion.bag import load_clips
    from top_policies.evaluation.runner import ControllerSpec, Evaluator, default_dirs
    from top_sim_bridge.config import SimConfig

    clip = load_clips(f"{ROOT}/bags/eval_M")[0]
    assert clip.source_id == "M/reach/test-0000"
    leans = []
    outcome = {}
    for text in ("residual+speed_limit:2.0", "residual+lean+speed_limit:2.0"):
        ev = Evaluator(ControllerSpec.parse(text, **default_dirs(str(ROOT))), SimConfig(payload_kg=3.0))
        hook = (lambda sim, ev=ev: leans.append((ev.lean.lean, *ev.lean.payload_kg))) if ev.lean else None
        outcome[text] = ev.run_clip(clip, on_tick=hook)
    assert outcome["residual+speed_limit:2.0"].fell_at is not None
    assert outcome["residual+lean+speed_limit:2.0"].fell_at is None
    lean = np.array(leans)
    assert np.median(lean[:, 1:], axis=0) == pytest.approx([3.0, 3.0], abs=0.2)
    assert lean[:, 0].max() > 0.08  # leaned back several degrees at the reach's far end


def test_the_evaluator_refuses_a_top_run_with_a_lean_it_was_not_trained_with():
    """models/top_residual was trained without the stance lean: run over the lean it is refused
    by name (``residual+lean+top`` runs the TOP trained over the lean instead)."""
    from dataclasses import replace

    from tests.conftest import ROOT
    from top_core.errors import ModelMetadataError
    from top_policies.evaluation.runner import ControllerSpec, Evaluator, default_dirs

    spec = ControllerSpec.parse("residual+top", **default_dirs(str(ROOT)))
    assert spec.top_dir.endswith("models/top_residual")
    with pytest.raises(ModelMetadataError, match="trained without the stance lean.*runs it with"):
        Evaluator(replace(spec, lean=True))

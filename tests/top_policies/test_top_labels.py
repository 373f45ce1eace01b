"""Timing labels for TOP's supervised term (top_policy/labels.py): the bisection over the ladder,
the labels file, the env's per-tick target and the supervised term that pulls towards it."""

import json
import os

import numpy as np
import pytest
import torch

from tests.conftest import SynthClip
from tests.top_policies.test_top_policy import GaussActor
from top_core.errors import ConfigError, UnknownNameError
from top_policies.top_policy.labels import LABELS_FORMAT, LabelSearch, bisect_label, labels_for, load_labels
from top_policies.top_policy.ppo import StandingEpisodeReplay, SupervisedTimingTerm

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LADDER = (0.5, 0.8, 1.0, 1.2, 1.5, 2.0, 100.0)


@pytest.mark.parametrize("limit", [0.3, 0.5, 0.8, 1.0, 1.2, 1.5, 2.0, 100.0])
@pytest.mark.parametrize("start", [1.5, 100.0, 0.5])
def test_bisection_finds_the_fastest_standing_rung(limit, start):
    """A clip that stands at every V <= limit: the label is the largest rung <= limit."""
    calls = []

    def stands(v):
        calls.append(v)
        return v <= limit

    label, stood, trials = bisect_label(stands, LabelSearch(LADDER, start))
    expected = max((v for v in LADDER if v <= limit), default=None)
    assert stood == (expected is not None)
    assert label == (expected if expected is not None else LADDER[0])
    assert trials == {v: v <= limit for v in calls} and len(calls) == len(set(calls))
    assert len(calls) <= 4  # about log2(8) runs for 7 rungs, never a rung twice


def test_label_search_refuses_a_bad_ladder_or_start():
    for ladder, start, why in (
        ((1.0,), 1.0, "at least 2"),
        ((1.0, 0.8), 1.0, "ascending"),
        ((0.8, 1.0), 1.2, "not a rung"),
        ((0.8, float("nan")), 0.8, r"\[0.001, 100\]"),
        ((0.8, 200.0), 0.8, r"\[0.001, 100\]"),
    ):
        with pytest.raises(ConfigError, match=why):
            LabelSearch(ladder, start)


def _write(path, doc):
    path.write_text(json.dumps(doc))
    return str(path)


def test_labels_file_is_checked_and_every_training_clip_needs_a_label(tmp_path):
    good = {"format": LABELS_FORMAT, "lower": "stiff_stance", "clips": {"a": {"label": 1.2}, "b": {"label": 100}}}
    path = _write(tmp_path / "l.json", good)
    assert load_labels(path, "stiff_stance") == {"a": 1.2, "b": 100.0}
    assert labels_for(["b", "a"], load_labels(path), path) == [100.0, 1.2]
    with pytest.raises(ConfigError, match=r"no label for 1 training clip.*'c'"):
        labels_for(["a", "c"], load_labels(path), path)
    with pytest.raises(ConfigError, match="made on lower body 'stiff_stance'.*models/lower_body"):
        load_labels(path, "models/lower_body")
    with pytest.raises(ConfigError, match="no such file"):
        load_labels(str(tmp_path / "missing.json"))
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(ConfigError, match="not readable JSON"):
        load_labels(str(tmp_path / "bad.json"))
    with pytest.raises(ConfigError, match="expected format"):
        load_labels(_write(tmp_path / "f.json", {"clips": {}}))
    bad_v = dict(good, clips={"a": {"label": float("inf")}})
    with pytest.raises(ConfigError, match="clip 'a' has label inf"):
        load_labels(_write(tmp_path / "v.json", bad_v))


def test_the_supervised_term_pulls_towards_each_samples_label_target():
    rp = StandingEpisodeReplay(capacity=10, max_episode_ticks=5)
    term = SupervisedTimingTerm(coeff=0.2, num_actions=2, std_grad=False, replay=rp, target="labels")
    actor = GaussActor(2)  # mean 0 for every observation, std 1
    target = torch.tensor([[0.3, -0.2]])
    term.record({"policy": torch.ones(1, 1), "sup_target": target}, torch.tensor([True]), torch.tensor([False]))
    loss = term.compute_loss(actor, None, 4)
    # the NLL of the recorded target, not of the constant guess
    assert float(loss.detach()) == pytest.approx(np.log(2 * np.pi) + 0.5 * (0.3**2 + 0.2**2), rel=1e-5)
    loss.backward()
    assert actor.w.grad[0, 0] < 0 < actor.w.grad[0, 1]  # mean pulled up on entry 0, down on entry 1
    # rollout masking: the target comes with the minibatch's observations
    roll = SupervisedTimingTerm(coeff=0.2, num_actions=2, std_grad=False, target="labels")

    class B:
        observations = {"sup_mask": torch.ones(1, 1), "sup_target": target}

    actor({"policy": torch.ones(1, 1)})
    assert float(roll.compute_loss(actor, B(), 1).detach()) == pytest.approx(float(loss.detach()), rel=1e-5)
    with pytest.raises(UnknownNameError, match="supervised_target"):
        SupervisedTimingTerm(coeff=0.2, num_actions=2, target="oracle")


def test_the_env_target_is_the_label_chunk_as_a_residual_over_the_guide():
    from top_policies.lower_body.config import LowerBodyEnvConfig
    from top_policies.lower_body.env import MotionLibrary
    from top_policies.top_policy.config import TopEnvConfig
    from top_policies.top_policy.env import LABEL_FLOOR_MARGIN, TopEnv
    from top_policies.top_policy.guide import BatchSpeedLimitGuide, residual_to_dt

    clips = [SynthClip(i, frames=300, amp=0.8) for i in range(2)]
    lib = MotionLibrary.from_clips(clips)
    cfg = TopEnvConfig(
        lower=LowerBodyEnvConfig(num_envs=4, use_latent=False, episode_length=1.0), guide="speed_limit:1.2"
    )

    def still(obs):
        return np.zeros((len(obs), 12), dtype=np.float32)

    labels = [0.5, 1.2]  # clip 0 slower than the guide, clip 1 at the guide
    env = TopEnv(cfg, lib, still, labels)
    floors = 0
    for _ in range(5):
        env.observe()
        lo = env.lower
        for k, c in enumerate(lo.clip):
            label = BatchSpeedLimitGuide(lib, labels[c], 10, 0.02).chunk(lo.clip[k : k + 1], lo.playhead[k : k + 1])[0]
            a, g = env.sup_target[k], env.guide_chunk[k]
            assert residual_to_dt(a, g) == pytest.approx(label, rel=1e-5)  # the target plays the label
            floor = label <= 0.01 + 1e-12
            floors += int(floor.sum())
            # at the original timing the target sits 0.2 decades inside the saturated side
            assert a[floor] == pytest.approx(np.log10(0.01 / g[floor]) - LABEL_FLOOR_MARGIN, abs=1e-6)
            assert a[~floor] == pytest.approx(np.log10(label[~floor] / g[~floor]), abs=1e-6)
            if c == 1:
                assert np.all(a[~floor] == pytest.approx(0.0, abs=1e-6))  # label = guide: the guess a = 0
        env.step(np.zeros((4, 10)))
    assert 0 < floors < 5 * 4 * 10  # both kinds of entries were checked
    with pytest.raises(ConfigError, match="1 timing labels for 2 clips"):
        TopEnv(cfg, lib, still, [1.0])


def test_training_with_labels_on_the_stiff_stance_with_z(tmp_path):
    """A labelled TOP trains on the stiff stance with z (the legs ignore it) and exports a policy
    that takes z; labels made on another lower body are refused."""
    from top_policies.lower_body.config import LowerBodyEnvConfig, PPOConfig
    from top_policies.lower_body.env import MotionLibrary
    from top_policies.top_policy.config import TopEnvConfig, TopTrainConfig
    from top_policies.top_policy.train import STIFF_STANCE, stiff_stance_policy, train, training_labels

    clips = [SynthClip(i, frames=200) for i in range(2)]
    latents = [np.random.default_rng(i).normal(size=(200, 64)).astype(np.float32) for i in range(2)]
    lib = MotionLibrary.from_clips(clips, latents)
    labels = _write(
        tmp_path / "labels.json",
        {"format": LABELS_FORMAT, "lower": STIFF_STANCE, "clips": {c.source_id: {"label": 0.8} for c in clips}},
    )
    cfg = TopTrainConfig(
        env=TopEnvConfig(
            lower=LowerBodyEnvConfig(num_envs=4, use_latent=True, episode_length=1.0), guide="speed_limit:1.2"
        ),
        ppo=PPOConfig(iterations=2, num_steps_per_env=8),
        lower_policy=STIFF_STANCE,
        supervised_labels=labels,
    )
    assert training_labels(cfg, lib) == [0.8, 0.8]
    policy, meta = stiff_stance_policy(cfg)
    assert meta["use_latent"] is True and meta["leg_gains"] == "hold"
    out = train(cfg, str(tmp_path / "trained"), lib, policy)
    assert out["latent_dim"] == 64 and out["guide"] == "speed_limit:1.2"
    assert "supervised_labels: " + labels in (tmp_path / "trained" / "config.yaml").read_text()
    # the export names the encoder whose z it was trained on; an evaluator with another refuses
    from top_core.errors import ModelMetadataError
    from top_policies.evaluation.runner import ControllerSpec, Evaluator
    from top_policies.model_metadata import sha256_file

    assert out["encoder"] == "vae" and out["encoder_id"] == sha256_file(f"{ROOT}/models/vae/encoder.onnx")[:16]
    spec = ControllerSpec.parse(
        "stiff_stance+top", top_dir=str(tmp_path / "trained"), encoder_dir=f"{ROOT}/models/vae_mtr"
    )
    with pytest.raises(ModelMetadataError, match="trained on z of encoder .* \\(vae\\), but .*vae_mtr is encoder"):
        Evaluator(spec)
    ev = Evaluator(
        ControllerSpec.parse("stiff_stance+top", top_dir=str(tmp_path / "trained"), encoder_dir=f"{ROOT}/models/vae")
    )
    assert ev.encoder is not None and ev.controller is None  # z reaches TOP; the legs have no policy
    log = ev.run_clip(SynthClip(0, frames=100), max_time=3.0)
    assert len(log.applied_dt) > 0 and np.all(np.asarray(log.applied_dt) >= 0.01)
    import dataclasses

    with pytest.raises(ConfigError, match="made on lower body"):
        training_labels(dataclasses.replace(cfg, lower_policy="models/lower_body"), lib)


def test_predictability_finds_a_label_that_follows_the_motion_and_not_a_random_one():
    from top_policies.top_policy.labels import predictability

    rng = np.random.default_rng(0)

    class C:
        def __init__(self, i, amp):
            self.source_id, self.category = f"c{i}", "x"
            t = np.arange(300) * 0.01
            self.velocities = amp * np.cos(2 * np.pi * 0.5 * t)[:, None] * np.ones((1, 15))

    amps = rng.uniform(0.2, 3.0, 60)
    clips = [C(i, a) for i, a in enumerate(amps)]
    ladder = (0.5, 1.0, 1.5, 2.0)
    faster_when_slow = {c.source_id: ladder[int(np.clip(3 - a, 0, 3))] for c, a in zip(clips, amps, strict=True)}
    r = predictability(clips, faster_when_slow, ladder)
    assert r["corr"] > 0.9 and r["clips"] == 60
    assert [row["V"] for row in r["constant"]] == list(ladder) and r["constant"][0]["stands"] == 1.0
    shuffled = {c.source_id: ladder[rng.integers(4)] for c in clips}
    assert predictability(clips, shuffled, ladder)["corr"] < 0.5

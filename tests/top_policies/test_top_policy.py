"""TOP: action mapping, vectorised chunk blending against the node's ChunkBlender, reward terms,
the supervised term and its omission on falls, a training smoke run, runtime refusal."""

import dataclasses
import json
import shutil

import numpy as np
import pytest
import torch

from tests.conftest import SynthClip
from top_core.errors import ConfigError, ModelMetadataError, UnknownNameError
from top_core.retiming import ChunkBlender
from top_core.robots import get_robot
from top_policies.lower_body.env import MotionLibrary
from top_policies.top_policy import rewards as R
from top_policies.top_policy.config import LEGACY_TOP_REWARDS, TopRewardWeights
from top_policies.top_policy.env import BatchChunkBlender, action_to_dt, dt_to_action
from top_policies.top_policy.ppo import StandingEpisodeReplay, SupervisedTimingTerm, TopPPO

ROBOT = get_robot()


def test_action_mapping_covers_the_dt_range():
    assert action_to_dt(np.array([-1.0, 0.0, 1.0, 5.0])) == pytest.approx([0.01, 0.055, 0.1, 0.1])
    assert dt_to_action(action_to_dt(np.array([-0.3, 0.4]))) == pytest.approx([-0.3, 0.4])


@pytest.mark.parametrize("order", ["oldest_first", "newest_first"])
def test_batch_blender_matches_the_nodes_blender(order):
    rng = np.random.default_rng(0)
    b = BatchChunkBlender(3, horizon=4, k=0.8, order=order)
    refs = [ChunkBlender(4, 0.8, order) for _ in range(3)]
    for t in range(9):
        chunk = rng.uniform(0.01, 0.1, (3, 4))
        if t == 5:
            b.reset([1])
            refs[1].reset()
        got = b.push(chunk)
        want = [r.push(c) for r, c in zip(refs, chunk, strict=True)]
        np.testing.assert_allclose(got, want, atol=1e-12)


def test_reward_terms():
    x = R.TopRewardInputs(
        dt=np.array([0.01, 0.1]),
        projected_gravity=np.tile([0.0, 0.0, -1.0], (2, 1)),
        base_ang_vel=np.zeros((2, 3)),
        upper_q=np.zeros((2, 15)),
        upper_target=np.zeros((2, 15)),
        chunk=np.full((2, 10), 0.01),
        last_chunk=np.full((2, 10), 0.01),
        fallen=np.array([False, True]),
        feet_center=np.zeros((2, 2)),
        com=np.zeros((2, 2)),
    )
    assert R.time(x) == pytest.approx([0.0, -1.0])  # slowing costs, linearly in dt
    assert R.upright(x) == pytest.approx([1.0, 1.0]) and R.tracking(x) == pytest.approx([1.0, 1.0])
    total, parts = R.compute(x, LEGACY_TOP_REWARDS)
    assert total[0] > total[1] and set(parts) == {
        "time",
        "upright",
        "base_ang_vel",
        "tracking",
        "dt_smooth",
        "termination",
    }


def test_paper_reward_terms_as_read():
    tilt = np.array([[0.0, 0.0, -1.0], [0.1, 0.0, -0.995], [0.6, 0.0, -0.8]])
    slow = np.full(10, 0.1)
    ramp = np.linspace(0.01, 0.1, 10)
    x = R.TopRewardInputs(
        dt=np.full(3, 0.01),
        projected_gravity=tilt,
        base_ang_vel=np.zeros((3, 3)),
        upper_q=np.zeros((3, 15)),
        upper_target=np.zeros((3, 15)),
        chunk=np.stack([np.full(10, 0.01), slow, ramp]),
        last_chunk=np.full((3, 10), 0.01),
        fallen=np.zeros(3, bool),
        feet_center=np.zeros((3, 2)),
        com=np.array([[0.0, 0.0], [0.03, 0.04], [1.0, 0.0]]),
    )
    assert R.gravity_projection(x) == pytest.approx([1.0, np.exp(-2.0), np.exp(-12.0)])
    assert R.balance_penalty(x) == pytest.approx([0.0, np.exp(2.0) - 1, np.exp(5.0) - 1])  # capped at 0.25
    assert R.support_constraint(x) == pytest.approx([0.0, np.log10(1.35), np.log10(8.0)])
    small = R.small_dt(x)
    assert small[0] == pytest.approx(10 * np.exp(-0.0002)) and small[1] == pytest.approx(10 * np.exp(-0.02))
    assert R.dt_chunk_smooth(x) == pytest.approx([0.0, 0.0, 0.09])
    assert R.dt_norm(x)[1] == pytest.approx(1.0)
    total, parts = R.compute(x, TopRewardWeights())  # the paper's table is the default
    assert set(parts) == {
        "gravity_projection",
        "balance_penalty",
        "support_constraint",
        "small_dt",
        "dt_chunk_smooth",
        "dt_norm",
    }
    assert total[0] > total[1] > total[2]


def test_the_speed_limit_guide_matches_the_node_retimer_and_maps_residuals():
    from top_core.retiming import ReferenceBuffer
    from top_core.retiming.retimers import SpeedLimit
    from top_policies.lower_body.env import MotionLibrary
    from top_policies.top_policy.guide import BatchSpeedLimitGuide, parse_guide, residual_to_dt

    rng = np.random.default_rng(3)

    class C:
        def __init__(self, i, n):
            self.source_id = f"c{i}"
            self.velocities = rng.uniform(-3.0, 3.0, (n, 15)) * (rng.uniform(size=(n, 1)) > 0.7)
            self.positions = np.cumsum(self.velocities, axis=0) * 0.01

    clips = [C(0, 120), C(1, 60)]
    lib = MotionLibrary.from_clips(clips)
    g = BatchSpeedLimitGuide(lib, 0.8, horizon=10, control_period=0.02)
    heads = np.array([0.0, 0.337, 1.15, 0.2, 0.59])
    ids = np.array([0, 0, 0, 1, 1])
    batch = g.chunk(ids, heads)
    for k, (c, t) in enumerate(zip(ids, heads, strict=True)):
        buf = ReferenceBuffer()
        for i in range(len(clips[c].positions)):
            buf.append(clips[c].positions[i], clips[c].velocities[i], last=i == len(clips[c].positions) - 1)
        assert batch[k] == pytest.approx(SpeedLimit(0.8, 10, 0.02, 0.3).chunk(buf, t))
    assert residual_to_dt(np.array([0.0, 1.0, -1.0, 0.5]), np.full(4, 0.02)) == pytest.approx(
        [0.02, 0.1, 0.01, 0.02 * 10**0.5]
    )
    assert parse_guide("original") is None and parse_guide("speed_limit:0.8") == 0.8
    for bad in ("speed_limit:x", "speed_limit:0", "fast"):
        with pytest.raises(ConfigError, match="guide"):
            parse_guide(bad)


class FakeActor:
    """A Gaussian with mean mu and std 1 over 2 actions."""

    def __init__(self, mu):
        self.mu = torch.tensor(mu, dtype=torch.float32)

    def get_output_log_prob(self, a):
        d = torch.distributions.Normal(self.mu, 1.0)
        return d.log_prob(a).sum(-1)


class Batch:
    def __init__(self, mask):
        self.observations = {"sup_mask": torch.tensor(mask, dtype=torch.float32)[:, None]}


def test_supervised_term_is_the_nll_of_the_initial_guess_and_skips_masked_samples():
    term = SupervisedTimingTerm(coeff=0.2, num_actions=2, reduction="sum")
    actor = FakeActor([[-1.0, -1.0], [1.0, 1.0], [5.0, 5.0]])
    nll_guess = 2 * 0.5 * np.log(2 * np.pi)
    nll_far = nll_guess + 2 * 0.5 * 4.0
    loss = term.compute_loss(actor, Batch([1.0, 1.0, 0.0]), 3)
    assert float(loss) == pytest.approx((nll_guess + nll_far) / 2)  # the third (fallen) sample is dropped
    assert term.last_mask_share == pytest.approx(2 / 3)
    assert term.mirror_loss_coeff == pytest.approx(0.1 / 0.5)
    # the option: NLL per predicted dt, the joint NLL over the chunk divided by its length
    per_dt = SupervisedTimingTerm(coeff=0.2, num_actions=2, reduction="mean").compute_loss(
        actor, Batch([1.0, 1.0, 0.0]), 3
    )
    assert float(per_dt) == pytest.approx(float(loss) / 2)
    with pytest.raises(UnknownNameError, match="supervised_reduction"):
        SupervisedTimingTerm(coeff=0.2, num_actions=2, reduction="max")


def test_mask_covers_exactly_the_steps_of_falling_episodes():
    """env 0: steps 0-1 then falls at 1, new episode 2-3 still running; env 1: timeout at step 2."""
    ppo = TopPPO.__new__(TopPPO)

    class St:
        dones = torch.tensor([[0, 0], [1, 0], [0, 1], [0, 0]], dtype=torch.float32).unsqueeze(-1)
        observations = {"sup_mask": torch.ones(4, 2, 1)}

    ppo.storage = St()
    ppo._fell = [torch.tensor(x) for x in ([False, False], [True, False], [False, False], [False, False])]
    ppo._mask_falling_episodes()
    mask = St.observations["sup_mask"][..., 0]
    assert mask[:, 0].tolist() == [0.0, 0.0, 1.0, 1.0]
    assert mask[:, 1].tolist() == [1.0, 1.0, 1.0, 1.0]


def test_replay_keeps_exactly_the_ticks_of_episodes_that_end_standing():
    """env 0 falls at tick 1 then runs on; env 1 times out at tick 2; nothing else finishes."""
    rp = StandingEpisodeReplay(capacity=100, max_episode_ticks=10)
    no = torch.tensor([False, False])
    for t, (done, fell) in enumerate(
        [
            (no, no),
            (torch.tensor([True, False]), torch.tensor([True, False])),
            (torch.tensor([False, True]), no),
            (no, no),
        ]
    ):
        obs = torch.tensor([[10.0 + t], [20.0 + t]])  # env 0: 10, 11, ...; env 1: 20, 21, ...
        rp.record(obs, done, fell)
    assert rp.size == 3 and sorted(rp.buffer[:3, 0].tolist()) == [20.0, 21.0, 22.0]
    assert rp.kept_share == pytest.approx(3 / 5)  # 2 fallen ticks dropped, 3 standing ticks kept
    assert set(rp.sample(50)[:, 0].tolist()) <= {20.0, 21.0, 22.0}
    assert StandingEpisodeReplay(5, 3).sample(4) is None  # nothing finished yet


def test_replay_is_a_ring_and_long_episodes_keep_their_newest_ticks():
    rp = StandingEpisodeReplay(capacity=4, max_episode_ticks=3)
    for t in range(5):  # one env, an episode of 5 ticks, stored as its newest 3 (ticks 2, 3, 4)
        rp.record(torch.tensor([[float(t)]]), torch.tensor([t == 4]), torch.tensor([False]))
    assert sorted(rp.buffer[: rp.size, 0].tolist()) == [2.0, 3.0, 4.0]
    for t in range(2):  # a second episode overwrites the oldest rows of the ring
        rp.record(torch.tensor([[100.0 + t]]), torch.tensor([t == 1]), torch.tensor([False]))
    assert rp.size == 4 and sorted(rp.buffer[:, 0].tolist()) == [3.0, 4.0, 100.0, 101.0]


class GaussActor:
    """A linear-mean Gaussian actor with the rsl_rl model interface used by the supervised term."""

    obs_groups = ["policy"]

    def __init__(self, n_actions):
        self.w = torch.zeros(1, n_actions, requires_grad=True)
        self.log_std = torch.zeros(n_actions, requires_grad=True)

    def __call__(self, obs, stochastic_output=False):
        self.mean = obs["policy"] @ self.w
        self.std = self.log_std.exp().expand_as(self.mean)

    @property
    def output_mean(self):
        return self.mean

    @property
    def output_std(self):
        return self.std

    def get_output_log_prob(self, a):
        return torch.distributions.Normal(self.mean, self.std).log_prob(a).sum(-1)


def test_episode_masked_term_uses_the_replay_and_can_leave_the_std_alone():
    rp = StandingEpisodeReplay(capacity=10, max_episode_ticks=5)
    term = SupervisedTimingTerm(coeff=0.2, num_actions=2, reduction="sum", std_grad=False, replay=rp)
    actor = GaussActor(2)
    assert float(term.compute_loss(actor, None, 4)) == 0.0  # empty replay: no supervised pull yet
    term.record({"policy": torch.ones(1, 1)}, torch.tensor([True]), torch.tensor([False]))
    loss = term.compute_loss(actor, None, 4)
    # mean 0, std 1, guess -1: joint NLL of two dims = 2 * (0.5 log 2 pi + 0.5)
    assert float(loss) == pytest.approx(2 * (0.5 * np.log(2 * np.pi) + 0.5))
    loss.backward()
    assert actor.log_std.grad is None  # the std gets no gradient from L_sup
    assert torch.all(actor.w.grad > 0)  # ... the mean is pulled down, towards the guess a = -1
    with_std = SupervisedTimingTerm(coeff=0.2, num_actions=2, std_grad=True, replay=rp)
    with_std.record({"policy": torch.ones(1, 1)}, torch.tensor([True]), torch.tensor([False]))
    with_std.compute_loss(actor, None, 4).backward()
    assert actor.log_std.grad is not None


def test_unknown_supervised_masking_is_refused():
    from top_policies.top_policy.config import TopTrainConfig

    with pytest.raises(UnknownNameError, match="supervised_masking.*rollout"):
        TopTrainConfig(supervised_masking="sometimes")
    with pytest.raises(UnknownNameError, match="supervised_reduction"):
        TopTrainConfig(supervised_reduction="max")
    with pytest.raises(UnknownNameError, match="supervised_masking"):
        TopPPO(actor=None, critic=None, storage=None, supervised={"masking": "sometimes"})


@pytest.fixture(scope="module")
def trained_top(tiny_lower_policy, tmp_path_factory):
    from top_policies.lower_body.config import LowerBodyEnvConfig, PPOConfig
    from top_policies.top_policy.config import TopEnvConfig, TopTrainConfig
    from top_policies.top_policy.train import lower_policy_fn, train

    out = str(tmp_path_factory.mktemp("top"))
    policy, _ = lower_policy_fn(tiny_lower_policy, ROBOT, 0.02)
    cfg = TopTrainConfig(
        env=TopEnvConfig(lower=LowerBodyEnvConfig(num_envs=4, use_latent=False, episode_length=1.0)),
        ppo=PPOConfig(iterations=2, num_steps_per_env=16),
        lower_policy=tiny_lower_policy,
    )
    meta = train(cfg, out, MotionLibrary.from_clips([SynthClip(i) for i in range(2)]), policy)
    return out, meta


def test_training_smoke_and_runtime(trained_top):
    from top_policies.top_policy.runtime import TopPolicyRuntime

    out, meta = trained_top
    assert meta["horizon"] == 10 and meta["iteration"] == 2 and meta["kind"] == "top_policy"
    rt = TopPolicyRuntime(out, ROBOT, 0.02)
    up = ROBOT.default_positions[12:]
    obs = rt.observation(
        ROBOT.default_positions, np.zeros(27), [1, 0, 0, 0], np.zeros(3), up, np.zeros(15), [1, 0, 0, 0, 1, 0], None
    )
    assert obs.shape == (1, meta["obs_dim"])
    chunk = rt.chunk(obs)
    assert chunk.shape == (10,) and np.all((chunk >= 0.01) & (chunk <= 0.1))


def test_runtime_refuses_a_wrong_horizon_or_a_tampered_file(trained_top, tmp_path):
    from top_policies.top_policy.runtime import TopPolicyRuntime

    out, _ = trained_top
    with pytest.raises(ModelMetadataError, match="horizon"):
        TopPolicyRuntime(out, ROBOT, 0.02, horizon=1)
    bad = tmp_path / "bad"
    shutil.copytree(out, bad)
    meta = json.loads((bad / "policy.json").read_text())
    meta["upper_joint_names"] = meta["upper_joint_names"][::-1]
    (bad / "policy.json").write_text(json.dumps(meta))
    with pytest.raises(ModelMetadataError, match="upper_joint_names"):
        TopPolicyRuntime(str(bad), ROBOT, 0.02)


def test_constant_dt_diagnostic_counts_the_episodes_that_end(tiny_lower_policy):
    from top_policies.lower_body.config import LowerBodyEnvConfig
    from top_policies.top_policy.config import TopEnvConfig
    from top_policies.top_policy.diagnose import constant_dt_fall_rates
    from top_policies.top_policy.train import lower_policy_fn

    policy, _ = lower_policy_fn(tiny_lower_policy, ROBOT, 0.02)
    cfg = TopEnvConfig(lower=LowerBodyEnvConfig(num_envs=3, use_latent=False, episode_length=0.4))
    rates = constant_dt_fall_rates(
        cfg, MotionLibrary.from_clips([SynthClip(i) for i in range(2)]), policy, [0.01, 0.1], ticks=45
    )
    assert [r.dt for r in rates] == [0.01, 0.1]
    for r in rates:  # 45 ticks of 20-tick episodes: every env ended at least twice
        assert r.ticks == 45 and r.episodes >= 6 and 0 <= r.falls <= r.episodes and 0.0 <= r.rate <= 1.0
    # a guided recipe's config still plays the constant itself, not the guide's chunk scaled by it
    guided = dataclasses.replace(cfg, guide="speed_limit:0.5")
    rates = constant_dt_fall_rates(
        guided, MotionLibrary.from_clips([SynthClip(i) for i in range(2)]), policy, [0.01, 0.1], ticks=45
    )
    assert [round(r.applied_dt, 6) for r in rates] == [0.01, 0.1]


def test_diagnostic_overrides_name_a_bad_assignment():
    from top_core.errors import ConfigError
    from top_policies.top_policy.diagnose import _set

    base = {"env": {"lower": {"random_start": 0.7}}}
    _set(base, "env.lower.random_start=0.0")
    assert base["env"]["lower"]["random_start"] == 0.0
    with pytest.raises(ConfigError, match="expected KEY=VALUE"):
        _set(base, "env.lower.random_start")
    with pytest.raises(ConfigError, match="'nothing' is not a section"):
        _set(base, "nothing.x=1")


def test_the_legacy_rewards_config_is_the_named_alternative():
    import pathlib

    import yaml

    from top_core.config import from_dict
    from top_policies.top_policy.config import TopTrainConfig

    root = pathlib.Path(__file__).resolve().parents[2]
    with open(root / "configs" / "top_legacy_rewards.yaml", encoding="utf-8") as f:
        cfg = from_dict(TopTrainConfig, yaml.safe_load(f))
    assert cfg.env.rewards == LEGACY_TOP_REWARDS


def test_the_supervised_settings_travel_in_the_runner_config_not_in_class_attributes():
    from top_policies.top_policy.config import TopTrainConfig
    from top_policies.top_policy.ppo import SupervisedSettings
    from top_policies.top_policy.train import rsl_rl_config

    cfg = TopTrainConfig(supervised_coef=0.3, supervised_masking="episode")
    sup = rsl_rl_config(cfg)["algorithm"]["supervised"]
    assert SupervisedSettings(**sup) == SupervisedSettings(
        coef=0.3,
        rl_coef=cfg.rl_coef,
        reduction=cfg.supervised_reduction,
        masking="episode",
        std_grad=cfg.supervised_std_grad,
        replay_capacity=cfg.supervised_replay,
        max_episode_ticks=int(round(cfg.env.lower.episode_length / cfg.env.lower.control_period)) + 1,
        guess_action=sup["guess_action"],
    )
    assert not hasattr(TopPPO, "supervised_coef")  # nothing configured through globals

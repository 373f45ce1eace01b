"""TOP: action mapping, vectorised chunk blending against the node's ChunkBlender, reward terms,
the supervised term and its omission on falls, a training smoke run, runtime refusal."""

import json
import shutil

import numpy as np
import pytest
import torch

from tests.conftest import SynthClip
from top_core.errors import ModelMetadataError, UnknownNameError
from top_core.retiming import ChunkBlender
from top_core.robots import get_robot
from top_policies.lower_body.env import MotionLibrary
from top_policies.top_policy import rewards as R
from top_policies.top_policy.config import TopRewardWeights
from top_policies.top_policy.env import BatchChunkBlender, action_to_dt, dt_to_action
from top_policies.top_policy.ppo import SupervisedTimingTerm, TopPPO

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
    x = R.TopRewardInputs(dt=np.array([0.01, 0.1]), projected_gravity=np.tile([0.0, 0.0, -1.0], (2, 1)),
                          base_ang_vel=np.zeros((2, 3)), upper_q=np.zeros((2, 15)), upper_target=np.zeros((2, 15)),
                          chunk=np.full((2, 10), 0.01), last_chunk=np.full((2, 10), 0.01),
                          fallen=np.array([False, True]))
    assert R.time(x) == pytest.approx([0.0, -1.0])  # slowing costs, linearly in dt
    assert R.upright(x) == pytest.approx([1.0, 1.0]) and R.tracking(x) == pytest.approx([1.0, 1.0])
    total, parts = R.compute(x, TopRewardWeights())
    assert total[0] > total[1] and set(parts) == set(R.TERMS)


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
        actor, Batch([1.0, 1.0, 0.0]), 3)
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


@pytest.fixture(scope="module")
def trained_top(tiny_lower_policy, tmp_path_factory):
    from top_policies.lower_body.config import LowerBodyEnvConfig, PPOConfig
    from top_policies.top_policy.config import TopEnvConfig, TopTrainConfig
    from top_policies.top_policy.train import lower_policy_fn, train

    out = str(tmp_path_factory.mktemp("top"))
    policy, _ = lower_policy_fn(tiny_lower_policy, ROBOT, 0.02)
    cfg = TopTrainConfig(env=TopEnvConfig(lower=LowerBodyEnvConfig(num_envs=4, use_latent=False, episode_length=1.0)),
                         ppo=PPOConfig(iterations=2, num_steps_per_env=16), lower_policy=tiny_lower_policy)
    meta = train(cfg, out, MotionLibrary.from_clips([SynthClip(i) for i in range(2)]), policy)
    return out, meta


def test_training_smoke_and_runtime(trained_top):
    from top_policies.top_policy.runtime import TopPolicyRuntime

    out, meta = trained_top
    assert meta["horizon"] == 10 and meta["iteration"] == 2 and meta["kind"] == "top_policy"
    rt = TopPolicyRuntime(out, ROBOT, 0.02)
    up = ROBOT.default_positions[12:]
    obs = rt.observation(ROBOT.default_positions, np.zeros(27), [1, 0, 0, 0], np.zeros(3), up, np.zeros(15),
                         [1, 0, 0, 0, 1, 0], None)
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

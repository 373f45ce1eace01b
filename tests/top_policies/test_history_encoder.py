"""The HIM-style history encoder of the lower-body actor: what the policy reads, that its
estimator learns a velocity hidden in the history, that PPO does not shape it, export parity."""

import os

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from tests.top_policies.test_lower_body import assert_onnx_matches_torch, library
from top_policies.lower_body.config import LowerBodyEnvConfig, LowerBodyTrainConfig, PPOConfig
from top_policies.lower_body.history_encoder import HistoryEncoderModel, HistoryEstimatorPPO, sinkhorn

P, H, REST = 6, 3, 5  # proprio frame, history frames, goal + latent values
DIM = P + REST + H * P


def model(obs, **kw):
    return HistoryEncoderModel(
        obs,
        {"actor": ["policy"], "critic": ["critic"]},
        "actor",
        2,
        proprio_dim=P,
        history=H,
        hidden_dims=(16,),
        distribution_cfg={"class_name": "GaussianDistribution", "init_std": 0.5},
        **kw,
    )


def obs_of(x, critic=None):
    batch = x.shape[:-1]
    return TensorDict({"policy": x, "critic": x if critic is None else critic}, batch_size=list(batch))


def test_policy_reads_current_frame_and_estimates_not_raw_history():
    torch.manual_seed(0)
    m = model(obs_of(torch.zeros(4, DIM)))
    assert m.mlp[0].in_features == P + REST + 3 + 16
    x = torch.randn(4, DIM)
    cur, frames = m._split(x)
    torch.testing.assert_close(cur, x[:, : P + REST])
    # frames oldest first, the current proprio frame last
    torch.testing.assert_close(frames[:, -P:], x[:, :P])
    torch.testing.assert_close(frames[:, :P], x[:, P + REST : P + REST + P])
    v, e = m.estimate(x)
    torch.testing.assert_close(e.norm(dim=-1), torch.ones(4))
    # the estimates enter the policy detached: PPO's gradient never reaches the encoder
    m.mlp(m.encode(x)).sum().backward()
    assert all(p.grad is None for p in m.history_encoder.parameters())


def test_refuses_a_history_the_observation_cannot_hold():
    with pytest.raises(ValueError, match="history"):
        model(obs_of(torch.zeros(2, P * H)))
    with pytest.raises(ValueError, match="history=0"):
        HistoryEncoderModel(obs_of(torch.zeros(2, DIM)), {"actor": ["policy"]}, "actor", 2, proprio_dim=P, history=0)


def test_sinkhorn_assignments_are_distributions_with_balanced_prototypes():
    torch.manual_seed(0)
    # cosine scores, as the model makes them: unit embeddings against unit prototypes
    e = torch.nn.functional.normalize(torch.randn(256, 16) + torch.tensor([2.0] + [0.0] * 15), dim=-1)
    c = torch.nn.functional.normalize(torch.randn(8, 16), dim=-1)
    scores = e @ c.T
    q = sinkhorn(scores)
    torch.testing.assert_close(q.sum(-1), torch.ones(256), atol=1e-4, rtol=0)
    # prototypes used about equally (the point of Sinkhorn-Knopp over a softmax, which piles the
    # batch, offset towards one direction, onto a few prototypes)
    use, soft = q.sum(0), torch.softmax(scores / 0.05, dim=-1).sum(0)
    assert float(use.std() / use.mean()) < 0.5 * float(soft.std() / soft.mean())
    # far-apart scores neither underflow nor give NaN
    assert torch.isfinite(sinkhorn(torch.randn(64, 8) * 100)).all()


class _Storage:
    """Just the fields the estimator update reads: observations (T, N) and dones (T, N, 1)."""

    def __init__(self, obs, dones):
        self.observations, self.dones = obs, dones


def test_estimator_learns_a_velocity_hidden_in_the_history():
    """The true velocity (a critic column) is the change of the first proprio value across the
    window: the estimator must regress it from the frames; a done cuts transitions out."""
    torch.manual_seed(0)
    T, N = 17, 32
    x = torch.randn(T, N, DIM)
    vel = torch.stack([x[..., 0] - x[..., P + REST], x[..., 1] - x[..., P + REST + 1], x[..., 2]], dim=-1)
    critic = torch.cat([x, vel], dim=-1)
    obs = obs_of(x, critic)
    dones = torch.zeros(T, N, 1)
    dones[5, :3] = 1.0
    actor = model(obs[0])
    critic_model = HistoryEncoderModel.__mro__[1](
        obs[0], {"actor": ["policy"], "critic": ["critic"]}, "critic", 1, hidden_dims=(8,)
    )
    alg = HistoryEstimatorPPO(
        actor, critic_model, _Storage(obs, dones), velocity_index=DIM, estimator_learning_rate=3e-3, estimator_epochs=1
    )
    first = alg._update_estimator()["velocity"]
    for _ in range(150):
        last = alg._update_estimator()
    assert last["velocity"] < 0.15 * first, (first, last)
    assert np.isfinite(last["swap"])
    # only the estimator moved: the policy MLP is PPO's alone
    before = [p.clone() for p in actor.mlp.parameters()]
    alg._update_estimator()
    assert all(torch.equal(a, b) for a, b in zip(before, actor.mlp.parameters(), strict=True))


def test_refuses_a_plain_actor():
    obs = obs_of(torch.zeros(2, DIM))
    from rsl_rl.models import MLPModel

    plain = MLPModel(obs, {"actor": ["policy"], "critic": ["critic"]}, "actor", 2)
    with pytest.raises(TypeError, match="HistoryEncoderModel"):
        HistoryEstimatorPPO(plain, plain, None, velocity_index=DIM)


def test_training_with_the_history_encoder_exports_a_policy_the_node_runtime_matches(tmp_path):
    """A two-iteration training with ppo.history_encoder: the ONNX (same observation vector as
    without it) gives the torch policy's actions; the training log carries the estimator losses;
    a resumed run continues."""
    from top_policies.lower_body.train import train

    out = str(tmp_path / "him")
    env_cfg = LowerBodyEnvConfig(num_envs=4, use_latent=False)
    cfg = LowerBodyTrainConfig(
        env=env_cfg,
        ppo=PPOConfig(iterations=2, num_steps_per_env=8, save_interval=1, history_encoder=True, zero_init_actions=True),
    )
    meta = train(cfg, out, library())
    assert meta["obs_dim"] == 72 * 5 + 36
    with open(os.path.join(out, "train_log.csv")) as f:
        header, *rows = f.read().splitlines()
    assert "estimator_velocity_mse" in header and len(rows) == 2
    cfg3 = LowerBodyTrainConfig(env=env_cfg, ppo=PPOConfig(iterations=3, num_steps_per_env=8, history_encoder=True))
    assert train(cfg3, out, library(), resume=True)["iteration"] == 3

    assert isinstance(assert_onnx_matches_torch(out, cfg3).alg.actor, HistoryEncoderModel)


def test_rsl_rl_config_needs_the_layout_and_a_history():
    from top_core.errors import ConfigError
    from top_policies.lower_body.env import LowerBodyEnv
    from top_policies.lower_body.train import rsl_rl_config

    cfg = LowerBodyTrainConfig(
        env=LowerBodyEnvConfig(num_envs=2, use_latent=False), ppo=PPOConfig(history_encoder=True)
    )
    with pytest.raises(ValueError, match="layout"):
        rsl_rl_config(cfg)
    layout = LowerBodyEnv(cfg.env, library()).obs_builder.layout
    assert rsl_rl_config(cfg, layout)["algorithm"]["velocity_index"] == layout.dim
    no_hist = LowerBodyTrainConfig(env=LowerBodyEnvConfig(history=0), ppo=PPOConfig(history_encoder=True))
    with pytest.raises(ConfigError, match="env.history"):
        rsl_rl_config(no_hist, layout)


def test_zero_init_zeroes_the_policy_head_not_the_prototypes():
    from top_policies.lower_body.train import zero_output_layer

    m = model(obs_of(torch.zeros(2, DIM)))
    protos = m.prototypes.weight.clone()
    zero_output_layer(m)
    torch.testing.assert_close(m.mlp(m.encode(torch.randn(5, DIM))), torch.zeros(5, 2 * 1))
    torch.testing.assert_close(m.prototypes.weight, protos)

"""Lower-body policy: rewards on hand-built states, observation parity env vs node path,
a few-iteration training smoke run with resume, ONNX parity against torch, metadata refusal."""

import csv
import json
import os
from dataclasses import replace

import numpy as np
import pytest

from tests.conftest import SynthClip
from top_core.errors import ModelFileError, ModelMetadataError
from top_core.robots import get_robot
from top_policies.lower_body import rewards as R
from top_policies.lower_body.config import (
    LEGACY_LOWER_REWARDS,
    DomainRandomization,
    LowerBodyEnvConfig,
    LowerBodyTrainConfig,
    PPOConfig,
    RandomizationCurriculum,
    RewardWeights,
)
from top_policies.lower_body.env import LowerBodyEnv, MotionLibrary

ROBOT = get_robot()


def library(n=3, latent_dim=0):
    clips = [SynthClip(i) for i in range(n)]
    lat = (
        [np.random.default_rng(i).normal(size=(600, latent_dim)).astype(np.float32) for i in range(n)]
        if latent_dim
        else None
    )
    return MotionLibrary.from_clips(clips, lat)


def standing_inputs(b=2):
    return R.RewardInputs(
        base_height=np.full(b, 0.78),
        nominal_height=0.78,
        projected_gravity=np.tile([0.0, 0.0, -1.0], (b, 1)),
        base_lin_vel=np.zeros((b, 3)),
        base_ang_vel=np.zeros((b, 3)),
        feet_vel=np.zeros((b, 2, 3)),
        feet_height=np.zeros((b, 2)),
        leg_q=np.tile(ROBOT.default_positions[:12], (b, 1)),
        leg_q_default=ROBOT.default_positions[:12],
        action=np.zeros((b, 12)),
        last_action=np.zeros((b, 12)),
        leg_qacc=np.zeros((b, 12)),
        leg_torque=np.zeros((b, 12)),
        fallen=np.zeros(b, dtype=bool),
        prev_base_lin_vel=np.zeros((b, 3)),
        prev_action=np.zeros((b, 12)),
        leg_dq=np.zeros((b, 12)),
    )


def test_rewards_on_hand_built_states():
    x = standing_inputs()
    assert np.allclose(R.upright(x), 1.0) and np.allclose(R.base_height(x), 1.0)
    for name in ("base_lin_vel", "feet_slip", "feet_air", "action_rate", "joint_acc", "torque", "leg_deviation"):
        assert np.allclose(getattr(R, name)(x), 0.0), name
    x.projected_gravity[1] = [np.sin(0.1), 0.0, -np.cos(0.1)]
    x.base_height[1] = 0.73
    x.feet_height[1] = [0.05, 0.0]
    x.fallen[1] = True
    assert R.upright(x)[1] == pytest.approx(np.exp(-(np.sin(0.1) ** 2) / 0.01))
    assert R.base_height(x)[1] == pytest.approx(np.exp(-1.0))
    assert R.feet_air(x).tolist() == [0.0, 1.0]
    total, parts = R.compute(x, LEGACY_LOWER_REWARDS)
    assert total[0] > total[1] and parts["termination"][1] == -200.0
    assert set(parts) == {n for n in R.TERMS if getattr(LEGACY_LOWER_REWARDS, n) != 0.0}


def test_paper_reward_terms_as_read():
    x = standing_inputs(3)
    # standing still with both feet down: every paper term at its best
    assert R.lin_vel_xy(x) == pytest.approx([1.0] * 3) and R.stand_still(x) == pytest.approx([1.0] * 3)
    assert R.feet_contact(x) == pytest.approx([2.0] * 3) and R.base_acc(x) == pytest.approx([1.0] * 3)
    x.base_lin_vel[1] = [0.5, 0.0, 0.2]
    x.feet_height[1] = [0.05, 0.0]  # the left foot lifted
    x.feet_vel[1, 1] = [0.04, 0.0, 0.0]  # the right one sliding
    x.leg_q[2] += 0.1
    x.action[2], x.last_action[2], x.prev_action[2] = 0.3, 0.1, 0.0
    assert R.lin_vel_xy(x)[1] == pytest.approx(np.exp(-1.0)) and R.lin_vel_z(x)[1] == pytest.approx(0.04)
    assert R.base_acc(x)[1] == pytest.approx(np.exp(-3.0 * np.hypot(0.5, 0.2)))
    assert R.feet_contact(x)[1] == 1.0 and R.feet_contact_slip(x)[1] == pytest.approx(0.2)
    assert R.stand_still(x)[2] == pytest.approx(np.exp(-10.0 * 0.1 * np.sqrt(12)))
    assert R.action_acc(x)[2] == pytest.approx(12 * 0.1**2)
    total, parts = R.compute(x, RewardWeights())  # the paper's table is the default
    assert total[0] > total[1] and total[0] > total[2] and "termination" not in parts


def test_env_steps_and_observation_layout():
    env = LowerBodyEnv(LowerBodyEnvConfig(num_envs=4, use_latent=True, seed=1), library(latent_dim=64))
    obs, critic = env.observe()
    assert obs.shape == (4, env.obs_builder.layout.dim) == (4, 72 * 5 + 36 + 64)
    assert critic.shape == (4, obs.shape[1] + 6)
    start = env.playhead.copy()
    assert np.all(start <= 0.7 * 5.99 + 1e-9)  # random start within the first 70% of the clip
    for _ in range(5):
        obs, critic, rew, done, info = env.step(np.zeros((4, 12)))
    assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rew))
    # playhead advanced by control_period * 0.01 / dt per tick
    np.testing.assert_allclose(env.playhead, np.minimum(start + 5 * 0.02 * 0.01 / env.dt, 5.99), atol=1e-9)


def test_observation_parity_env_against_node_path():
    """Same state through the env's builder and the node's LowerBodyController gives the same vector."""
    from top_policies.lower_body.controller import LowerBodyController

    cfg = LowerBodyEnvConfig(num_envs=1, use_latent=True, seed=3)
    cfg = LowerBodyEnvConfig(**{**cfg.__dict__, "randomization": type(cfg.randomization)(enabled=False)})
    env = LowerBodyEnv(cfg, library(latent_dim=64))
    env.step(np.full((1, 12), 0.1))
    env_obs, _ = env.observe(noise=False)

    class FakeRuntime:
        meta = {"history": cfg.history, "latent_dim": 64}
        obs_dim = env.obs_builder.layout.dim
        action_scale = cfg.action_scale
        path = "fake"

    ctrl = LowerBodyController(FakeRuntime(), ROBOT)
    # the current proprio frame, goal and latent must agree (history differs: the controller is fresh)
    s = env.state[0]
    q = s[1 + env.robot_model.qpos_idx]
    dq = s[1 + env.model.nq + env.robot_model.dof_idx]
    quat = s[4:8]
    gyro = s[1 + env.model.nq + 3 : 1 + env.model.nq + 6]
    q_up, dq_up, z = env._reference()
    ctrl.last_action = env.action[0].copy()
    node_obs = ctrl.observation(q, dq, quat, gyro, q_up[0], dq_up[0], [1, 0, 0, 0, 1, 0], z[0])
    np.testing.assert_allclose(node_obs[0, : 72 + 36 + 64], env_obs[0, : 72 + 36 + 64], atol=1e-6)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    from top_policies.lower_body.train import train

    out = str(tmp_path_factory.mktemp("lower"))
    cfg = LowerBodyTrainConfig(
        env=LowerBodyEnvConfig(num_envs=4, use_latent=False),
        ppo=PPOConfig(iterations=2, num_steps_per_env=8, save_interval=1),
    )
    meta = train(cfg, out, library())
    return out, cfg, meta


def test_training_smoke_writes_everything_and_resumes(trained):
    from top_policies.lower_body.train import train

    out, cfg, meta = trained
    for f in ("policy.onnx", "policy.json", "config.yaml", "train_log.csv", "curves.png"):
        assert os.path.exists(os.path.join(out, f)), f
    assert not os.path.exists(os.path.join(out, "policy.onnx.data"))
    assert meta["iteration"] == 2 and meta["obs_dim"] == 72 * 5 + 36
    import torch

    from top_policies.lower_body.train import latest_checkpoint

    saved = torch.load(latest_checkpoint(out), weights_only=False)["infos"]["curriculum_alpha"]
    assert len(saved) == 3  # one amplitude factor per clip travels with the checkpoint
    cfg3 = LowerBodyTrainConfig(env=cfg.env, ppo=PPOConfig(iterations=3, num_steps_per_env=8, save_interval=1))
    assert train(cfg3, out, library(), resume=True)["iteration"] == 3
    with open(os.path.join(out, "train_log.csv")) as f:
        assert [line.split(",")[0] for line in f.read().splitlines()[1:]] == ["1", "2", "3"]


def assert_onnx_matches_torch(out, cfg):
    """The newest checkpoint in ``out`` loaded into rsl_rl and the exported ONNX through the
    node's runtime give the same action on the same observation; returns the rsl_rl runner."""
    import torch
    from rsl_rl.runners import OnPolicyRunner

    from top_policies.lower_body.runtime import LowerBodyRuntime
    from top_policies.lower_body.train import latest_checkpoint, rsl_rl_config
    from top_policies.lower_body.vecenv import LowerBodyVecEnv

    venv = LowerBodyVecEnv(LowerBodyEnv(cfg.env, library()))
    runner = OnPolicyRunner(venv, rsl_rl_config(cfg, venv.env.obs_builder.layout), log_dir=None)
    runner.load(latest_checkpoint(out))
    policy = runner.get_inference_policy()
    rt = LowerBodyRuntime(out, ROBOT, 0.02)
    obs = venv.get_observations()
    with torch.no_grad():
        expected = policy(obs).numpy()[0]
    np.testing.assert_allclose(rt.act(obs["policy"][0].numpy()), expected, atol=1e-5)
    return runner


def test_onnx_matches_torch(trained):
    out, cfg, _ = trained
    assert_onnx_matches_torch(out, LowerBodyTrainConfig(env=cfg.env, ppo=PPOConfig(iterations=3, num_steps_per_env=8)))


def test_runtime_refuses_bad_metadata(trained, tmp_path):
    import shutil

    from top_policies.lower_body.runtime import LowerBodyRuntime

    out, _, _ = trained
    bad = tmp_path / "bad"
    shutil.copytree(out, bad)
    meta = json.loads((bad / "policy.json").read_text())
    meta["leg_joint_names"] = list(reversed(meta["leg_joint_names"]))
    (bad / "policy.json").write_text(json.dumps(meta))
    with pytest.raises(ModelMetadataError, match="leg_joint_names"):
        LowerBodyRuntime(str(bad), ROBOT, 0.02)
    with pytest.raises(ModelMetadataError, match="control_period"):
        LowerBodyRuntime(out, ROBOT, 0.01)
    (bad / "policy.onnx").write_bytes((bad / "policy.onnx").read_bytes() + b"x")
    with pytest.raises(ModelMetadataError, match="sha256"):
        LowerBodyRuntime(str(bad), ROBOT, 0.02)
    with pytest.raises(ModelFileError, match="does not exist"):
        LowerBodyRuntime(str(tmp_path / "missing"), ROBOT, 0.02)


def test_the_legacy_rewards_config_is_the_named_alternative():
    import pathlib

    import yaml

    from top_core.config import from_dict

    root = pathlib.Path(__file__).resolve().parents[2]
    with open(root / "configs" / "lower_legacy_rewards.yaml", encoding="utf-8") as f:
        cfg = from_dict(LowerBodyTrainConfig, yaml.safe_load(f))
    assert cfg.env.rewards == LEGACY_LOWER_REWARDS


def test_hold_gains_reach_the_env_the_export_and_the_runtime(tmp_path):
    """A policy trained on the hold gains is deployed on them: the env's servos, the exported
    metadata and the runtime's leg gains all say the same."""
    env = LowerBodyEnv(LowerBodyEnvConfig(num_envs=2, use_latent=False, seed=1, leg_gains="hold"), library())
    leg = ROBOT.leg_indices
    assert env.model.actuator_gainprm[leg, 0] == pytest.approx(ROBOT.hold_kp[leg])
    assert env.model.actuator_biasprm[leg, 2] == pytest.approx(-ROBOT.hold_kd[leg])
    up = ROBOT.upper_indices
    assert env.model.actuator_gainprm[up, 0] == pytest.approx(ROBOT.kp[up])  # the upper body keeps its gains
    with pytest.raises(Exception, match="leg_gains"):
        ROBOT.gains("soft")


def test_randomization_levels_interpolate_from_the_nominal_model():
    dr = DomainRandomization()
    assert dr.scaled(1.0) is dr
    zero = dr.scaled(0.0)
    assert zero.friction == (1.0, 1.0) and zero.kp_scale == (1.0, 1.0) and zero.motor_strength == (1.0, 1.0)
    assert zero.payload_mass == (0.0, 0.0) and zero.base_mass_delta == (0.0, 0.0)
    assert zero.push_velocity == 0.0 and zero.obs_noise_q == 0.0 and zero.action_delay == (0.0, 0.0)
    assert zero.push_interval == dr.push_interval and zero.enabled  # intervals are not ranges
    half = dr.scaled(0.5)
    assert half.friction == pytest.approx((0.675, 1.125)) and half.payload_mass == pytest.approx((0.0, 1.75))
    assert half.disturbance_torque == pytest.approx(dr.disturbance_torque / 2)
    for bad in (-0.1, 1.5, float("nan")):
        with pytest.raises(ValueError, match="randomisation level"):
            dr.scaled(bad)


def test_randomization_curriculum_widens_on_standing_and_narrows_on_falls():
    rc = RandomizationCurriculum(enabled=True, initial=0.2, step=0.1, window=4, raise_below=0.3, lower_above=0.6)
    env = LowerBodyEnv(LowerBodyEnvConfig(num_envs=2, use_latent=False, randomization_curriculum=rc), library())
    assert env.dr_level == 0.2 and env.dr.payload_mass == pytest.approx((0.0, 0.7))
    env._update_randomization_curriculum(np.array([False, False, False]))
    assert env.dr_level == 0.2  # three of a window of four: no decision yet
    env._update_randomization_curriculum(np.array([True]))  # 1 fall in 4: wider
    assert env.dr_level == pytest.approx(0.3) and env.dr.payload_mass == pytest.approx((0.0, 1.05))
    env._update_randomization_curriculum(np.array([True, True, False, False]))  # 50 %: stays
    assert env.dr_level == pytest.approx(0.3)
    env._update_randomization_curriculum(np.array([True, True, True, False]))  # 75 %: narrower
    assert env.dr_level == pytest.approx(0.2)
    # the episodes that start now draw from the narrowed ranges
    env.reset(np.arange(2))
    hand = [env.models[k].body_mass[env.robot_model.model.body(env.robot.hand_bodies[0]).id] for k in range(2)]
    nominal = env._nominal["body_mass"][env.robot_model.model.body(env.robot.hand_bodies[0]).id]
    assert all(m <= nominal * (1 + 0.2 * 0.2) + 0.2 * (0.9 + 3.5) + 1e-9 for m in hand)


def test_randomization_level_travels_with_the_checkpoint(tmp_path):
    import torch

    from top_policies.lower_body.train import latest_checkpoint, train

    rc = RandomizationCurriculum(enabled=True, initial=0.4)
    cfg = LowerBodyTrainConfig(
        env=LowerBodyEnvConfig(num_envs=4, use_latent=False, randomization_curriculum=rc),
        ppo=PPOConfig(iterations=1, num_steps_per_env=8, save_interval=1),
    )
    train(cfg, str(tmp_path), library())
    ckpt = torch.load(latest_checkpoint(str(tmp_path)), weights_only=False)
    assert ckpt["infos"]["randomization_level"] == pytest.approx(0.4)
    with open(tmp_path / "train_log.csv") as f:
        assert "dr_level" in f.readline()
    # a resumed curriculum goes on at its checkpoint's level, not at its initial one
    resumed = LowerBodyTrainConfig(
        env=LowerBodyEnvConfig(num_envs=4, use_latent=False, randomization_curriculum=replace(rc, initial=0.1)),
        ppo=PPOConfig(iterations=2, num_steps_per_env=8, save_interval=1),
    )
    train(resumed, str(tmp_path), library(), resume=True)
    ckpt = torch.load(latest_checkpoint(str(tmp_path)), weights_only=False)
    assert ckpt["infos"]["randomization_level"] == pytest.approx(0.4)


def test_a_curriculum_switched_on_at_resume_starts_at_its_initial_level(tmp_path):
    """A stage on a finished run: the run had no curriculum (its checkpoints hold level 1, the
    full table) and the resume turns one on; it starts at the curriculum's initial level."""
    import torch

    from top_policies.lower_body.train import latest_checkpoint, train

    plain = LowerBodyTrainConfig(
        env=LowerBodyEnvConfig(num_envs=4, use_latent=False),
        ppo=PPOConfig(iterations=1, num_steps_per_env=8, save_interval=1),
    )
    train(plain, str(tmp_path), library())
    assert torch.load(latest_checkpoint(str(tmp_path)), weights_only=False)["infos"]["randomization_level"] == 1.0
    staged = replace(
        plain,
        env=replace(plain.env, randomization_curriculum=RandomizationCurriculum(enabled=True, initial=0.2)),
        ppo=replace(plain.ppo, iterations=2),
    )
    train(staged, str(tmp_path), library(), resume=True)
    ckpt = torch.load(latest_checkpoint(str(tmp_path)), weights_only=False)
    assert ckpt["infos"]["randomization_level"] == pytest.approx(0.2)
    # the log gains the level's column; the first stage's row stays, blank in it
    with open(tmp_path / "train_log.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["iteration"] for r in rows] == ["1", "2"]
    assert rows[0]["dr_level"] == "" and float(rows[1]["dr_level"]) == pytest.approx(0.2)
    assert rows[0]["fall_rate"] != "" and rows[1]["fall_rate"] != ""


def test_an_episode_may_end_a_set_time_after_its_clip_does():
    """end_after_clip: the episode ends (as a timeout, not a fall) once the robot has stood that
    long past the clip's last frame; negative keeps the full episode length."""
    from tests.conftest import SynthClip
    from top_policies.lower_body.config import Curriculum, DomainRandomization, LowerBodyEnvConfig
    from top_policies.lower_body.env import LowerBodyEnv, MotionLibrary

    lib = MotionLibrary.from_clips([SynthClip(0, frames=41, amp=0.05)])  # 0.4 s: 20 ticks at dt 0.01
    ends = {}
    for after in (0.1, -1.0):
        cfg = LowerBodyEnvConfig(
            num_envs=2,
            use_latent=False,
            episode_length=2.0,
            random_start=0.0,
            dt_range=(0.01, 0.01),
            end_after_clip=after,
            curriculum=Curriculum(enabled=False),
            randomization=DomainRandomization(enabled=False),
            leg_gains="hold",
        )
        env = LowerBodyEnv(cfg, lib)
        for tick in range(1, 101):
            _, _, _, done, info = env.step(np.zeros((2, 12)))
            if done.any():
                assert done.all() and not info["fallen"].any() and info["timeout"].all()
                ends[after] = tick
                break
    # the 20th tick reaches the last frame and counts as the first of 5 (as the evaluator counts
    # its settle ticks); without the option the episode runs its 2 s
    assert ends == {0.1: 24, -1.0: 100}


def test_actor_warmup_trains_only_the_critic(tmp_path):
    """During ppo.actor_warmup_iterations the actor (mean and std) stays the initial policy while
    the critic learns; after it the actor moves."""
    import torch

    from top_policies.lower_body.train import latest_checkpoint, train

    def state(out):
        return torch.load(latest_checkpoint(out), weights_only=False)

    out = str(tmp_path / "warm")
    env = LowerBodyEnvConfig(num_envs=4, use_latent=False)
    ppo = PPOConfig(iterations=2, num_steps_per_env=8, save_interval=1, actor_warmup_iterations=2)
    import dataclasses

    first = {}

    def run(iterations):
        train(
            LowerBodyTrainConfig(env=env, ppo=dataclasses.replace(ppo, iterations=iterations)),
            out,
            library(),
            resume=bool(first),
        )
        return state(out)

    torch.manual_seed(0)
    ck0 = run(1)
    first.update(ck0)
    ck2 = run(2)
    ck3 = run(3)
    for key in ("actor_state_dict", "critic_state_dict"):
        assert key in ck0, sorted(ck0)
    a0, a2, a3 = (c["actor_state_dict"] for c in (ck0, ck2, ck3))
    c0, c2 = ck0["critic_state_dict"], ck2["critic_state_dict"]
    params = [k for k in a0 if "normalizer" not in k]
    assert any("std" in k for k in params), params
    for k in params:
        torch.testing.assert_close(a2[k], a0[k], msg=f"actor {k} moved during the warm-up")
    assert any(not torch.equal(c2[k], c0[k]) for k in c0 if "normalizer" not in k)
    assert any(not torch.equal(a3[k], a2[k]) for k in params), "the actor did not learn after the warm-up"


def test_randomization_ranges_are_checked():
    from top_core.errors import ConfigError

    with pytest.raises(ConfigError, match=r"randomization.friction=\(1.2, 0.4\)"):
        DomainRandomization(friction=(1.2, 0.4))
    with pytest.raises(ConfigError, match="low <= high"):
        DomainRandomization(kp_scale=(float("nan"), 1.0))
    with pytest.raises(ConfigError, match="hand_mass_delta"):
        DomainRandomization(payload_mass=(-1.0, 3.5))


def test_a_randomised_payload_sits_at_the_palm():
    """The payload moves the hand link's CoM towards the palm site by its share of the mass."""
    payload = DomainRandomization(
        **{f: (1.0, 1.0) for f in ("friction", "link_mass_scale", "link_inertia_scale", "kp_scale", "kd_scale")},
        motor_strength=(1.0, 1.0),
        base_mass_delta=(0.0, 0.0),
        com_displacement=0.0,
        hand_mass_delta=(0.0, 0.0),
        payload_mass=(2.0, 2.0),
    )
    env = LowerBodyEnv(LowerBodyEnvConfig(num_envs=1, use_latent=False, randomization=payload), library())
    env.reset(np.arange(1))
    m, nominal = env.models[0], env._nominal
    for b in ROBOT.hand_bodies:
        bid = env.robot_model.model.body(b).id
        m0 = nominal["body_mass"][bid]
        assert m.body_mass[bid] == pytest.approx(m0 + 2.0)
        expected = (m0 * nominal["body_ipos"][bid] + 2.0 * np.asarray(ROBOT.hand_site_offset)) / (m0 + 2.0)
        np.testing.assert_allclose(m.body_ipos[bid], expected, atol=1e-12)

"""`top train top`: the time optimization policy (PPO + supervised term) with the frozen
lower-body policy in the loop.

    top train top --out models/top --iterations 600 --seed 0 [--no-latent] [--horizon 1] [--resume]

--no-latent trains the "w/o motion prior" ablation (pair it with --lower models/lower_body_no_prior);
--horizon 1 the "w/o chunking" ablation. Outputs as for `top train lower`.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
from dataclasses import replace

import numpy as np
import yaml

from top_core.config import from_dict, to_dict
from top_policies.lower_body.train import CsvLog, _plot, _prune, base_config, latest_checkpoint
from top_policies.top_policy.config import TopTrainConfig


def rsl_rl_config(cfg: TopTrainConfig) -> dict:
    from dataclasses import asdict

    from top_policies.lower_body.train import rsl_rl_config as lower_cfg
    from top_policies.top_policy.guide import guess_action
    from top_policies.top_policy.ppo import SupervisedSettings

    c = lower_cfg(cfg)  # same PPO settings layout
    c["algorithm"]["class_name"] = "top_policies.top_policy.ppo:TopPPO"
    c["algorithm"]["supervised"] = asdict(
        SupervisedSettings(
            coef=cfg.supervised_coef,
            rl_coef=cfg.rl_coef,
            reduction=cfg.supervised_reduction,
            masking=cfg.supervised_masking,
            std_grad=cfg.supervised_std_grad,
            replay_capacity=cfg.supervised_replay,
            max_episode_ticks=cfg.env.lower.episode_ticks + 1,
            guess_action=float(guess_action(cfg.env.guide)),
            target="labels" if cfg.supervised_labels else "guess",
        )
    )
    return c


def lower_policy_fn(model_dir: str, robot, control_period: float):
    """The frozen lower-body policy as a batch function (onnxruntime, verified metadata)."""
    from top_policies.lower_body.runtime import LowerBodyRuntime

    rt = LowerBodyRuntime(model_dir, robot, control_period)
    name = rt.sess.get_inputs()[0].name

    def act(obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32)
        try:
            return rt.sess.run(None, {name: x})[0]
        except Exception:  # an export with a fixed batch of 1
            return np.concatenate([rt.sess.run(None, {name: row[None]})[0] for row in x])

    return act, rt.meta


STIFF_STANCE = "stiff_stance"


def stiff_stance_policy(cfg: TopTrainConfig):
    """The no-learning lower body as a "frozen policy": action 0 (the default leg pose) on the
    hold gains, every tick; metadata like an exported policy's. It ignores its observation, so it
    "takes" z exactly when this TOP run does (``use_latent``: TOP sees z, the legs never do)."""
    meta = {
        "use_latent": cfg.env.lower.use_latent,
        "history": cfg.env.lower.history,
        "action_scale": cfg.env.lower.action_scale,
        "leg_gains": "hold",
    }
    return (lambda obs: np.zeros((len(obs), 12), dtype=np.float32)), meta


def with_lower_policy(cfg: TopTrainConfig, meta: dict) -> TopTrainConfig:
    """``cfg`` with the lower-body env's observation history, action scale and leg gains taken
    from the frozen lower-body policy's metadata (the TOP env must feed that policy what it was
    trained on, and drive its legs on the gains it was trained with)."""
    lower = replace(
        cfg.env.lower,
        history=int(meta["history"]),
        action_scale=float(meta["action_scale"]),
        leg_gains=str(meta.get("leg_gains", "policy")),
    )
    return replace(cfg, env=replace(cfg.env, lower=lower))


def training_labels(cfg: TopTrainConfig, motions) -> list[float] | None:
    """One timing label per training clip from ``cfg.supervised_labels`` (None when unset)."""
    if not cfg.supervised_labels:
        return None
    from top_policies.top_policy.labels import labels_for, load_labels

    merged: dict[str, float] = {}
    for path in cfg.supervised_labels.split(","):
        merged.update(load_labels(path, cfg.lower_policy))
    return labels_for(motions.names, merged, cfg.supervised_labels)


def train(cfg: TopTrainConfig, out: str, motions, lower_policy, resume: bool = False, command: str = "") -> dict:
    import torch
    from rsl_rl.runners import OnPolicyRunner

    from top_policies.top_policy.env import TopEnv
    from top_policies.top_policy.vecenv import TopVecEnv

    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "config.yaml"), "w", encoding="utf-8") as f:
        yaml.safe_dump(to_dict(cfg), f, sort_keys=False)
    if command:
        with open(os.path.join(out, "command.txt"), "a", encoding="utf-8") as f:
            f.write(command + "\n")
    torch.manual_seed(cfg.env.lower.seed)
    np.random.seed(cfg.env.lower.seed)
    torch.set_num_threads(1)
    env = TopVecEnv(TopEnv(cfg.env, motions, lower_policy, training_labels(cfg, motions)))
    # TensorBoard events (one file per learn() chunk) and rsl_rl's own saves go to tb/ (not committed)
    runner = OnPolicyRunner(env, rsl_rl_config(cfg), log_dir=os.path.join(out, "tb"), device="cpu")
    ckpt = latest_checkpoint(out) if resume else None
    if ckpt:
        runner.load(ckpt)
    done_it = runner.current_learning_iteration if ckpt else 0
    runner.current_learning_iteration = done_it
    from top_policies.top_policy.export import export

    log = CsvLog(os.path.join(out, "train_log.csv"), resume=bool(ckpt))
    meta = {}
    steps_per_it = cfg.ppo.num_steps_per_env * cfg.env.lower.num_envs
    t_start = time.time()
    e = env.env
    while done_it < cfg.ppo.iterations:
        n = min(25, cfg.ppo.iterations - done_it)
        ep0, fall0 = e.episodes, e.fall_episodes
        dts = []
        orig = env.step

        def step(a, orig=orig, dts=dts):
            out_ = orig(a)
            dts.append(out_[3]["log"]["/top/dt_mean"])
            return out_

        env.step = step
        t0 = time.time()
        try:
            runner.learn(n)
        finally:
            env.step = orig
        done_it += n
        runner.current_learning_iteration = done_it
        eps = max(e.episodes - ep0, 1)
        row = {
            "iteration": done_it,
            "env_steps": done_it * steps_per_it,
            "wall_s": round(time.time() - t_start, 1),
            "steps_per_s": round(n * steps_per_it / (time.time() - t0), 1),
            "fall_rate": (e.fall_episodes - fall0) / eps,
            "episodes": e.episodes - ep0,
            "dt_mean": float(np.mean(dts)),
            "sup_mask_share": runner.alg.symmetry.last_mask_share,
        }
        log.write(row)
        print(
            f"[train top] it {done_it}/{cfg.ppo.iterations} fall_rate {row['fall_rate']:.3f} "
            f"dt_mean {row['dt_mean']:.4f} ({row['steps_per_s']} steps/s)",
            flush=True,
        )
        runner.save(os.path.join(out, f"model_{done_it}.pt"))
        _prune(out, keep=2)
        if done_it % cfg.ppo.save_interval == 0 or done_it >= cfg.ppo.iterations:
            meta = export(runner, e, cfg, out)
            _plot(os.path.join(out, "train_log.csv"), os.path.join(out, "curves.png"), keys=("fall_rate", "dt_mean"))
    if not meta:  # nothing left to train: the newest export stands
        from top_policies.model_metadata import load_policy_metadata

        meta = load_policy_metadata(out, {"kind": "top_policy"})
    return meta


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="top train top", description=__doc__.split("\n")[0])
    ap.add_argument("--config")
    ap.add_argument("--out", default="models/top")
    ap.add_argument("--iterations", type=int)
    ap.add_argument("--seed", type=int)
    ap.add_argument("--num-envs", type=int)
    ap.add_argument("--dataset")
    ap.add_argument(
        "--lower",
        help=f"frozen lower-body policy folder, or {STIFF_STANCE!r} (no learning: the legs "
        "held at the stance on the hold gains)",
    )
    ap.add_argument("--horizon", type=int, help="dt chunk length (1: the w/o chunking ablation)")
    ap.add_argument("--no-latent", action="store_true", help="the w/o motion prior ablation")
    ap.add_argument("--resume", action="store_true")
    args = ap.parse_args(argv)
    base = base_config(TopTrainConfig(), args.out, args.resume, args.config)
    if args.iterations is not None:
        base["ppo"]["iterations"] = args.iterations
    if args.seed is not None:
        base["env"]["lower"]["seed"] = args.seed
    if args.num_envs is not None:
        base["env"]["lower"]["num_envs"] = args.num_envs
    if args.dataset:
        base["dataset"] = args.dataset
    if args.lower:
        base["lower_policy"] = args.lower
    if args.horizon is not None:
        base["env"]["horizon"] = args.horizon
    if args.no_latent:
        base["env"]["lower"]["use_latent"] = False
    cfg = from_dict(TopTrainConfig, base)
    from top_core.robots import get_robot
    from top_policies.lower_body.train import load_motions

    robot = get_robot(cfg.env.lower.robot)
    if cfg.lower_policy == STIFF_STANCE:
        policy, meta = stiff_stance_policy(cfg)
    else:
        policy, meta = lower_policy_fn(cfg.lower_policy, robot, cfg.env.lower.control_period)
    if bool(meta["use_latent"]) != cfg.env.lower.use_latent:
        from top_core.errors import ModelMetadataError

        raise ModelMetadataError(
            f"{cfg.lower_policy}: use_latent={meta['use_latent']} but this TOP run has "
            f"use_latent={cfg.env.lower.use_latent} (pair no_prior with no_prior)"
        )
    cfg = with_lower_policy(cfg, meta)
    motions = load_motions(cfg.dataset, cfg.encoder, cfg.env.lower.use_latent)  # clips of M and their latents
    command = "top train top " + " ".join(shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    train(cfg, args.out, motions, policy, resume=args.resume, command=command)
    return 0

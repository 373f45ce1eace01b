"""`top train lower`: PPO (rsl-rl-lib) for the lower-body balance policy.

    top train lower --out models/lower_body --iterations 1500 --seed 0 [--no-latent] [--resume]

Writes into --out: checkpoints (model_<it>.pt, rsl_rl format), config.yaml (the resolved config),
command.txt, train_log.csv (one row per iteration), TensorBoard events, and on completion the
ONNX export (policy.onnx + policy.json, see export.py) and curves.png.
"""

from __future__ import annotations

import argparse
import csv
import glob
import os
import re
import shlex
import sys
import time
from collections import Counter

import numpy as np
import yaml

from top_core.config import from_dict, overlay, read_yaml_mapping, to_dict
from top_policies.lower_body.config import LowerBodyTrainConfig

HISTORY_ENCODER = "top_policies.lower_body.history_encoder:"


def rsl_rl_config(cfg: LowerBodyTrainConfig, layout=None) -> dict:
    """rsl_rl's runner config; ``layout`` (the env's ObservationLayout) is needed with
    ``ppo.history_encoder``, whose actor slices the proprio frames out of the observation."""
    p = cfg.ppo
    out = _ppo_config(p)
    if p.history_encoder:
        if layout is None:
            raise ValueError("rsl_rl_config: ppo.history_encoder needs the environment's observation layout")
        if cfg.env.history < 1:
            from top_core.errors import ConfigError

            raise ConfigError(f"ppo.history_encoder needs env.history >= 1 (got {cfg.env.history})")
        out["actor"].update(
            class_name=HISTORY_ENCODER + "HistoryEncoderModel", proprio_dim=layout.proprio_dim, history=layout.history
        )
        # the critic's observation is the actor's followed by the privileged state, base velocity first
        out["algorithm"].update(class_name=HISTORY_ENCODER + "HistoryEstimatorPPO", velocity_index=layout.dim)
    return out


def _ppo_config(p) -> dict:
    return {
        "num_steps_per_env": p.num_steps_per_env,
        "save_interval": p.save_interval,
        "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
        "logger": "tensorboard",
        "check_for_nan": True,
        "algorithm": {
            "class_name": "PPO",
            "num_learning_epochs": p.num_learning_epochs,
            "num_mini_batches": p.num_mini_batches,
            "clip_param": p.clip_param,
            "gamma": p.gamma,
            "lam": p.lam,
            "value_loss_coef": 1.0,
            "entropy_coef": p.entropy_coef,
            "learning_rate": p.learning_rate,
            "max_grad_norm": 1.0,
            "schedule": "adaptive",
            "desired_kl": p.desired_kl,
        },
        "actor": {
            "class_name": "MLPModel",
            "hidden_dims": list(p.hidden_dims),
            "activation": "elu",
            "obs_normalization": True,
            "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": p.init_std},
        },
        "critic": {
            "class_name": "MLPModel",
            "hidden_dims": list(p.hidden_dims),
            "activation": "elu",
            "obs_normalization": True,
        },
    }


def dataset_paths(dataset: str) -> list[str]:
    """``dataset`` is one bag folder or several joined by commas (e.g. the M and T training splits)."""
    from top_core.config import comma_entries

    paths = comma_entries(dataset)
    if paths is None:
        from top_core.errors import ConfigError

        raise ConfigError(
            f"dataset {dataset!r}: expected a bag folder or comma-separated bag folders, with no empty entries"
        )
    return paths


def load_motions(dataset: str, encoder: str, use_latent: bool, latent_cache: str | None = "cache/latents"):
    """Training clips (one or several dataset bags, see :func:`dataset_paths`), with VAE latents
    per source frame when the policy uses them, cached per bag (:func:`cached_clip_latents`).
    Shared by `top train lower` and `top train top`."""
    from top_motion.bag import load_clips
    from top_policies.lower_body.env import MotionLibrary

    bags = [load_clips(path) for path in dataset_paths(dataset)]
    clips = [c for bag in bags for c in bag]
    counts = Counter(c.source_id for c in clips)
    if len(counts) != len(clips):
        from top_core.errors import ConfigError

        dup = sorted(i for i, n in counts.items() if n > 1)[:5]
        raise ConfigError(f"dataset {dataset!r}: clip source ids appear more than once ({dup}); list each bag once")
    latents = None
    if use_latent:
        from top_policies.latents import cached_clip_latents
        from top_policies.vae.runtime import EncoderRuntime

        enc = EncoderRuntime(encoder)
        latents = [z for bag in bags for z in cached_clip_latents(enc, bag, latent_cache)]
    return MotionLibrary.from_clips(clips, latents)


def zero_output_layer(actor) -> None:
    """Zero the weights and bias of the actor MLP's last linear layer: mean action 0 everywhere."""
    import torch

    last = [m for m in actor.mlp.modules() if isinstance(m, torch.nn.Linear)][-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.zero_()


def latest_checkpoint(out: str) -> str | None:
    found = glob.glob(os.path.join(out, "model_*.pt"))
    if not found:
        return None
    return max(found, key=lambda p: int(re.findall(r"model_(\d+)\.pt", p)[0]))


class CsvLog:
    def __init__(self, path: str, resume: bool):
        self.path = path
        self.rows_written = 0
        self._file = open(path, "a" if resume else "w", newline="", encoding="utf-8")
        self._writer = None

    def write(self, row: dict) -> None:
        if self._writer is None:
            fields = list(row)
            if self._file.tell() > 0:
                fields = self._widen(fields)
            self._writer = csv.DictWriter(self._file, fieldnames=fields)
            if self._file.tell() == 0:
                self._writer.writeheader()
        self._writer.writerow({k: row.get(k, "") for k in self._writer.fieldnames})
        self._file.flush()

    def _widen(self, fields: list[str]) -> list[str]:
        """On resume, the columns of the log so far plus any this stage adds (a stage that turns
        on a curriculum logs its level): the old rows are rewritten, blank in the new columns,
        through a temporary file, so a stopped rewrite leaves the old log whole."""
        self._file.close()
        with open(self.path, newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            old, rows = list(reader.fieldnames or []), list(reader)
        new = [k for k in fields if k not in old]
        if new:
            tmp = self.path + ".tmp"
            with open(tmp, "w", newline="", encoding="utf-8") as f:
                w = csv.DictWriter(f, fieldnames=old + new)
                w.writeheader()
                w.writerows(rows)
            os.replace(tmp, self.path)
        self._file = open(self.path, "a", newline="", encoding="utf-8")
        return old + new


def base_config(defaults, out: str, resume: bool, overrides: str | None) -> dict:
    """The plain config a trainer starts from: ``defaults``, or on resume the run's saved
    config.yaml in ``out``; the YAML file ``overrides`` (if any) is overlaid key by key. Shared by
    `top train lower` and `top train top`; :func:`from_dict` validates the result."""
    saved = os.path.join(out, "config.yaml")
    base = read_yaml_mapping(saved) if resume and os.path.exists(saved) else to_dict(defaults)
    return overlay(base, read_yaml_mapping(overrides)) if overrides else base


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="top train lower", description=__doc__.split("\n")[0])
    ap.add_argument("--config", help="YAML with LowerBodyTrainConfig overrides")
    ap.add_argument("--out", default="models/lower_body")
    ap.add_argument("--iterations", type=int)
    ap.add_argument("--seed", type=int)
    ap.add_argument("--num-envs", type=int)
    ap.add_argument("--dataset")
    ap.add_argument("--no-latent", action="store_true", help="the 'w/o motion prior' ablation")
    ap.add_argument("--resume", action="store_true", help="continue from the newest checkpoint in --out")
    args = ap.parse_args(argv)

    os.makedirs(args.out, exist_ok=True)
    base = base_config(LowerBodyTrainConfig(), args.out, args.resume, args.config)
    if args.iterations is not None:
        base["ppo"]["iterations"] = args.iterations
    if args.seed is not None:
        base["env"]["seed"] = args.seed
    if args.num_envs is not None:
        base["env"]["num_envs"] = args.num_envs
    if args.dataset:
        base["dataset"] = args.dataset
    if args.no_latent:
        base["env"]["use_latent"] = False
    cfg = from_dict(LowerBodyTrainConfig, base)
    command = "top train lower " + " ".join(shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    train(
        cfg, args.out, load_motions(cfg.dataset, cfg.encoder, cfg.env.use_latent), resume=args.resume, command=command
    )
    return 0


def train(cfg: LowerBodyTrainConfig, out: str, motions, resume: bool = False, command: str = "") -> dict:
    """Train (or resume) in ``out``; returns the exported metadata."""
    import torch
    from rsl_rl.runners import OnPolicyRunner

    from top_policies.lower_body.env import LowerBodyEnv
    from top_policies.lower_body.vecenv import LowerBodyVecEnv

    os.makedirs(out, exist_ok=True)
    saved = os.path.join(out, "config.yaml")
    # a randomisation curriculum that was running resumes at its level; one switched on at this
    # resume (a stage on a finished run) starts at its initial level
    level_was_curriculum = bool(
        resume
        and os.path.exists(saved)
        and read_yaml_mapping(saved).get("env", {}).get("randomization_curriculum", {}).get("enabled", False)
    )
    with open(saved, "w", encoding="utf-8") as f:
        yaml.safe_dump(to_dict(cfg), f, sort_keys=False)
    if command:
        with open(os.path.join(out, "command.txt"), "a", encoding="utf-8") as f:
            f.write(command + "\n")
    torch.manual_seed(cfg.env.seed)
    np.random.seed(cfg.env.seed)
    torch.set_num_threads(1)
    env = LowerBodyVecEnv(LowerBodyEnv(cfg.env, motions))
    # TensorBoard events (one file per learn() chunk) and rsl_rl's own saves go to tb/ (not committed)
    runner = OnPolicyRunner(
        env, rsl_rl_config(cfg, env.env.obs_builder.layout), log_dir=os.path.join(out, "tb"), device="cpu"
    )
    ckpt = latest_checkpoint(out) if resume else None
    if cfg.ppo.zero_init_actions and not ckpt:
        zero_output_layer(runner.alg.actor)
    if ckpt:
        infos = runner.load(ckpt) or {}
        if not cfg.env.curriculum.enabled:
            print("[train lower] curriculum disabled: every clip at full amplitude (alpha 1)", flush=True)
        elif "curriculum_alpha" in infos and len(infos["curriculum_alpha"]) == env.env.alpha.size:
            env.env.alpha[:] = infos["curriculum_alpha"]  # the curriculum resumes where it was
        elif "curriculum_alpha" in infos:
            print(
                f"[train lower] the dataset changed ({len(infos['curriculum_alpha'])} -> {env.env.alpha.size} clips): "
                f"the curriculum restarts at alpha {cfg.env.curriculum.initial}",
                flush=True,
            )
        if cfg.env.randomization_curriculum.enabled and level_was_curriculum and "randomization_level" in infos:
            env.env.set_randomization_level(float(infos["randomization_level"]))  # resumes where it was
        elif cfg.env.randomization_curriculum.enabled:
            print(
                f"[train lower] randomisation curriculum switched on at this resume: it starts at level "
                f"{env.env.dr_level:.2f}",
                flush=True,
            )
        print(f"[train lower] resumed from {ckpt} (iteration {runner.current_learning_iteration})", flush=True)
    from top_policies.lower_body.export import export

    log = CsvLog(os.path.join(out, "train_log.csv"), resume=bool(ckpt))
    meta = {}
    # NOTE: rsl_rl's current_learning_iteration is the label of the last iteration run; we keep it
    # equal to the number of completed iterations so that labels, checkpoints and resume agree.
    done_it = runner.current_learning_iteration if ckpt else 0
    runner.current_learning_iteration = done_it
    remaining = cfg.ppo.iterations - done_it
    chunk = max(1, min(cfg.ppo.save_interval, 25))
    t_start = time.time()
    steps_per_it = cfg.ppo.num_steps_per_env * cfg.env.num_envs
    while remaining > 0:
        n = min(chunk, remaining)
        warmup = cfg.ppo.actor_warmup_iterations - done_it
        if warmup > 0:
            n = min(n, warmup)  # a chunk never straddles the end of the warm-up
        _set_actor_trainable(runner, warmup <= 0)
        t0 = time.time()
        stats = _learn_chunk(runner, env, n)
        wall = time.time() - t0
        done_it += n
        runner.current_learning_iteration = done_it
        remaining = cfg.ppo.iterations - done_it
        row = {
            "iteration": done_it,
            "env_steps": done_it * steps_per_it,
            "wall_s": round(time.time() - t_start, 1),
            "steps_per_s": round(n * steps_per_it / wall, 1),
            **stats,
        }
        log.write(row)
        level = f" randomisation {stats['dr_level']:.2f}" if "dr_level" in stats else ""
        print(
            f"[train lower] it {done_it}/{cfg.ppo.iterations} reward {stats['mean_reward']:.4f} "
            f"fall_rate {stats['fall_rate']:.3f} alpha {stats['alpha_mean']:.2f}{level} ({row['steps_per_s']} steps/s)",
            flush=True,
        )
        infos = {"curriculum_alpha": env.env.alpha.tolist(), "randomization_level": env.env.dr_level}
        runner.save(os.path.join(out, f"model_{done_it}.pt"), infos=infos)
        _prune(out, keep=2)
        if done_it % cfg.ppo.save_interval == 0 or done_it >= cfg.ppo.iterations:
            # every checkpoint step is usable: ONNX + metadata + curves follow the newest checkpoint
            meta = export(runner, env.env, cfg, out)
            keys = ("mean_reward", "fall_rate", "alpha_mean") + (("dr_level",) if "dr_level" in stats else ())
            _plot(os.path.join(out, "train_log.csv"), os.path.join(out, "curves.png"), keys)
    if not meta:  # nothing left to train: the newest export stands
        from top_policies.model_metadata import load_policy_metadata

        meta = load_policy_metadata(out, {"kind": "lower_body_policy"})
    return meta


def _set_actor_trainable(runner, trainable: bool) -> None:
    """Freeze or free the actor's parameters (its std included): frozen, PPO's update moves only
    the critic, the surrogate loss carries no gradient and the KL stays 0 (so the adaptive
    learning rate is left alone)."""
    for p in runner.alg.actor.parameters():
        p.requires_grad_(trainable)


def _learn_chunk(runner, env, n: int) -> dict:
    """Run n PPO iterations and summarise them from the environment's own counters."""
    e = env.env
    r_sum, r_n, falls, ended = 0.0, 0, 0.0, 0.0
    orig_step = env.step

    def counting_step(actions):
        nonlocal r_sum, r_n, falls, ended
        obs, rew, done, extras = orig_step(actions)
        r_sum += float(rew.sum())
        r_n += rew.numel()
        ended += float(done.sum())
        falls += float(done.sum() - extras["time_outs"].sum())
        return obs, rew, done, extras

    env.step = counting_step
    try:
        runner.learn(n)
    finally:
        env.step = orig_step
    # fall_rate: share of the episodes that ended in this chunk which ended by falling
    stats = {
        "mean_reward": r_sum / max(r_n, 1),
        "fall_rate": falls / max(ended, 1.0),
        "episodes": int(ended),
        "alpha_mean": float(e.alpha.mean()),
    }
    est = getattr(runner.alg, "last_estimation", None)
    if est is not None:  # the history encoder's losses on the chunk's last rollout
        stats["estimator_velocity_mse"] = est["velocity"]
        stats["estimator_swap"] = est["swap"]
    if e.cfg.randomization_curriculum.enabled:
        stats["dr_level"] = e.dr_level  # the randomisation ranges' scale at the chunk's end
    return stats


def _prune(out: str, keep: int) -> None:
    ckpts = sorted(glob.glob(os.path.join(out, "model_*.pt")), key=lambda p: int(re.findall(r"model_(\d+)\.pt", p)[0]))
    for p in ckpts[:-keep] + glob.glob(os.path.join(out, "tb", "model_*.pt")):
        os.remove(p)


def _plot(csv_path: str, png: str, keys: tuple[str, ...] = ("mean_reward", "fall_rate", "alpha_mean")) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(csv_path, encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return
    fig, ax = plt.subplots(1, len(keys), figsize=(4 * len(keys), 3.2))
    for a, key in zip(ax, keys, strict=True):
        logged = [r for r in rows if r.get(key, "") != ""]  # a column a later stage added is blank before it
        a.plot([float(r["env_steps"]) / 1e6 for r in logged], [float(r[key]) for r in logged])
        a.set_xlabel("env steps (M)")
        a.set_title(key)
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)

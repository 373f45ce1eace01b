"""`top train vae`: train the motion-prior beta-VAE, checkpoint every epoch, export, evaluate.

    top train vae [--config FILE] [--out DIR] [--resume] [--epochs N] [--seed S] [--window W] [--latent D]

Reads top to bottom in :func:`train`: config -> clips and windows (:func:`load_data`) -> model,
optimiser and lr schedule (:func:`build_state`, restored by :func:`restore_checkpoint`) -> epochs
(:func:`train_epoch`, then :func:`evaluate` on the validation windows, :func:`record_epoch`,
:func:`save_checkpoint`) -> :func:`publish`: vae.pt -> ONNX + metadata -> parity check -> test-set
evaluation -> curves, results.md, result.json.

Writes into ``--out`` (default ``models/vae``):

    vae.pt, encoder.onnx, decoder.onnx, metadata.json   the model (exported from the last epoch)
    config.yaml, command.txt                            resolved config, command line(s) used
    train_log.csv, curves.png, results.md               per-epoch losses, their plot, final numbers
    checkpoints/last.pt (+ config.yaml beside it)       every epoch, for --resume (not committed)
    tb/                                                 TensorBoard scalars (not committed)

Determinism: the epoch's window order, its centre phase and the reparameterisation noise are
seeded from (seed, epoch), so a resumed run continues exactly as an uninterrupted one would.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import os
import shlex
import sys
import time
from dataclasses import dataclass, field

import numpy as np
import torch
import yaml

from top_core.config import from_dict, load_yaml, to_dict
from top_core.errors import ConfigError
from top_core.robots import get_robot
from top_policies.vae.config import VaeConfig
from top_policies.vae.data import (
    ClipArrays,
    ClipSource,
    WindowSet,
    frame_statistics,
    load_source,
    source_available,
    source_for,
    split_clips,
)
from top_policies.vae.features import window_stride
from top_policies.vae.losses import cyclical_beta, vae_loss
from top_policies.vae.model import MotionVAE, count_parameters

DEFAULT_OUT = "models/vae"
LOG_COLUMNS = (
    "epoch",
    "step",
    "lr",
    "beta",
    "train_loss",
    "train_recon",
    "train_rot",
    "train_q",
    "train_dq",
    "train_kl",
    "val_recon",
    "val_rot",
    "val_q",
    "val_dq",
    "val_kl",
    "epoch_s",
    "wall_s",
)
# Keys that may differ between a checkpoint's config and a resumed run's.
RESUMABLE_CHANGES = {("train", "epochs"), ("train", "max_minutes")}
# the loss terms averaged over an epoch's windows
LOSS_TERMS = ("total", "recon", "rot", "q", "dq", "kl")


@dataclass
class TrainResult:
    out_dir: str
    epochs_done: int
    steps: int
    wall_s: float
    parameters: int
    stopped_by_budget: bool
    last: dict
    evaluation: dict = field(default_factory=dict)  # set name -> {recon, rot, q, dq, kl, clips, windows}
    parity: float | None = None


# ------------------------------------------------------------------ data
@dataclass
class RunData:
    """The clips of one run and the windows cut from them."""

    train_clips: list[ClipArrays]
    val_clips: list[ClipArrays]
    train_set: WindowSet
    val_set: WindowSet | None  # None without validation clips
    eval_every: int  # source frames between the centres of evaluation windows


def _clips(cfg: VaeConfig, train_source: ClipSource | None, val_source: ClipSource | None):
    robot = get_robot(cfg.robot)
    names = robot.upper_joint_names
    sp = cfg.data.source_period
    clips = load_source(train_source or source_for(cfg.data.train), names, sp, cfg.data.max_clips)
    if val_source is not None or cfg.data.val:
        return clips, load_source(val_source or source_for(cfg.data.val), names, sp)
    return split_clips(clips, cfg.train.val_fraction, cfg.train.seed)


def load_data(cfg: VaeConfig, train_source: ClipSource | None = None, val_source: ClipSource | None = None) -> RunData:
    """Training and validation clips (``cfg.data`` where a source is not given; without a
    validation source, ``cfg.train.val_fraction`` of the training clips) and their windows: 2W+1
    frames one control period apart."""
    stride = window_stride(cfg.data.control_period, cfg.data.source_period)
    train_clips, val_clips = _clips(cfg, train_source, val_source)
    W = cfg.model.window_half
    return RunData(
        train_clips,
        val_clips,
        WindowSet(train_clips, W, stride),
        WindowSet(val_clips, W, stride) if val_clips else None,
        cfg.train.eval_stride or stride,
    )


@torch.no_grad()
def evaluate(vae: MotionVAE, windows: WindowSet, cfg: VaeConfig, every: int, batch: int = 1024) -> dict:
    """Deterministic losses (decode the posterior mean) over windows centred every ``every`` frames,
    plus the joint errors in physical units (``q_rmse`` rad, ``dq_rmse`` rad/s)."""
    vae.eval()
    lay = vae.layout
    g, lo, hi = windows.centers(every)
    sums = {"recon": 0.0, "rot": 0.0, "q": 0.0, "dq": 0.0, "kl": 0.0}
    sse_q = sse_dq = 0.0
    for i in range(0, g.size, batch):
        x = torch.from_numpy(windows.gather(g[i : i + batch], lo[i : i + batch], hi[i : i + batch]))
        out, mu, logvar = vae(x, sample=False)
        target = vae.targets(x)
        t = vae_loss(out, target, mu, logvar, lay, cfg.loss, 0.0).items()
        for k in sums:
            sums[k] += t[k] * x.shape[0]
        err = out - target
        sse_q += float(((err[..., lay.out_q] * vae.std[lay.q]) ** 2).sum())
        sse_dq += float(((err[..., lay.out_dq] * vae.std[lay.dq]) ** 2).sum())
    n = max(g.size, 1)
    per_joint = n * vae.frames * lay.num_joints
    return {k: v / n for k, v in sums.items()} | {
        "windows": int(g.size),
        "q_rmse": (sse_q / per_joint) ** 0.5,
        "dq_rmse": (sse_dq / per_joint) ** 0.5,
    }


# ------------------------------------------------------------------ files
def _save_yaml(cfg: VaeConfig, path: str) -> None:
    with open(path, "w", encoding="utf-8") as f:
        yaml.safe_dump(to_dict(cfg), f, sort_keys=False)


def _atomic_torch_save(obj: dict, path: str) -> None:
    torch.save(obj, path + ".tmp")
    os.replace(path + ".tmp", path)


def _config_diff(a: dict, b: dict, prefix: tuple = ()) -> list[tuple]:
    out = []
    for k in sorted(set(a) | set(b)):
        va, vb = a.get(k), b.get(k)
        if isinstance(va, dict) and isinstance(vb, dict) and k not in ("test",):
            out += _config_diff(va, vb, prefix + (k,))
        elif va != vb:
            out.append(prefix + (k,))
    return out


def _read_log(path: str, upto_epoch: int) -> list[dict]:
    if not os.path.isfile(path):
        return []
    with open(path, newline="", encoding="utf-8") as f:
        return [r for r in csv.DictReader(f) if int(r["epoch"]) <= upto_epoch]


def _write_log(path: str, rows: list[dict]) -> None:
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=LOG_COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: r[k] for k in LOG_COLUMNS})


def _fmt(v) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def write_run_files(cfg: VaeConfig, out_dir: str, command: str, resume: bool) -> None:
    """config.yaml (the resolved config) and command.txt (appended to when resuming)."""
    _save_yaml(cfg, os.path.join(out_dir, "config.yaml"))
    if command:
        with open(os.path.join(out_dir, "command.txt"), "a" if resume else "w", encoding="utf-8") as f:
            f.write(("# resumed\n" if resume else "") + command + "\n")


# ------------------------------------------------------------------ model, optimiser, schedule
def apply_warmup(
    opt: torch.optim.Optimizer, step: int, warmup_steps: int, period: int = 0, restart_warmup: float = 0.0
) -> None:
    """Scale the scheduler's lr linearly: over ``warmup_steps`` from the start, and over
    ``restart_warmup`` of each later restart ``period``. The scheduler sets the lr afresh from its
    closed form every step, so the scaling never accumulates."""
    if period and step >= period:
        pos, length = step % period, int(restart_warmup * period)
    else:
        pos, length = step, warmup_steps
    if pos < length:
        for group in opt.param_groups:
            group["lr"] *= (pos + 1) / length


@dataclass(frozen=True)
class Schedule:
    """The step budget of a run and its lr restarts."""

    steps_per_epoch: int
    total_steps: int  # over cfg.train.epochs; the KL cycles and lr restarts span it
    restart: int  # steps per lr restart: one per KL cycle

    @classmethod
    def for_run(cls, cfg: VaeConfig, train_set: WindowSet) -> Schedule:
        n_centres = train_set.centers(cfg.train.center_stride)[0].size
        steps_per_epoch = math.ceil(n_centres / cfg.train.batch_size)
        if cfg.train.max_batches_per_epoch:
            steps_per_epoch = min(steps_per_epoch, cfg.train.max_batches_per_epoch)
        total_steps = cfg.train.epochs * steps_per_epoch
        return cls(steps_per_epoch, total_steps, max(1, round(total_steps / cfg.loss.kl_cycles)))


@dataclass
class TrainState:
    """The model, its optimiser and lr scheduler, and the counters a checkpoint restores."""

    vae: MotionVAE
    opt: torch.optim.Adam
    sched: torch.optim.lr_scheduler.CosineAnnealingWarmRestarts
    epoch: int = 0  # epochs done
    step: int = 0  # optimiser steps done
    wall0: float = 0.0  # wall time (s) of the calls before this one (resumed runs)
    beta: float = 0.0  # KL weight of the last step of this call

    def warmup(self, cfg: VaeConfig, schedule: Schedule) -> None:
        """Apply the warmup scaling for the current step to the scheduled lr."""
        apply_warmup(self.opt, self.step, cfg.train.warmup_steps, schedule.restart, cfg.train.restart_warmup)


def build_state(cfg: VaeConfig, n_joints: int, train_clips: list[ClipArrays], schedule: Schedule) -> TrainState:
    """A freshly initialised VAE (normalised by the statistics of ``train_clips``), Adam and the
    cosine schedule with one warm restart per KL cycle, the lr of step 0 warmed up."""
    vae = MotionVAE(cfg.model, n_joints)
    vae.set_statistics(*frame_statistics(train_clips, vae.layout))
    opt = torch.optim.Adam(vae.parameters(), lr=cfg.train.lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingWarmRestarts(
        opt, T_0=schedule.restart, T_mult=1, eta_min=cfg.train.lr_min
    )
    state = TrainState(vae, opt, sched)
    state.warmup(cfg, schedule)
    return state


# ------------------------------------------------------------------ checkpoints
def read_checkpoint(path: str, cfg: VaeConfig) -> dict:
    """The checkpoint at ``path``, refused when its config differs from ``cfg`` in more than
    :data:`RESUMABLE_CHANGES`."""
    if not os.path.isfile(path):
        raise ConfigError(f"--resume: no checkpoint at {path}; start without --resume")
    ckpt = torch.load(path, map_location="cpu", weights_only=False)
    # re-read through the dataclass: keys added since the checkpoint take their defaults
    saved = to_dict(from_dict(VaeConfig, ckpt["config"]))
    diff = [d for d in _config_diff(saved, to_dict(cfg)) if d not in RESUMABLE_CHANGES]
    if diff:
        raise ConfigError(
            f"--resume: config differs from the checkpoint's in {['.'.join(d) for d in diff]}; "
            f"only {sorted('.'.join(d) for d in RESUMABLE_CHANGES)} may change"
        )
    return ckpt


def restore_checkpoint(state: TrainState, ckpt: dict) -> None:
    """Model, optimiser, scheduler and counters from ``ckpt`` (the statistics travel in the model)."""
    state.vae.load_state_dict(ckpt["model"])
    state.opt.load_state_dict(ckpt["optimizer"])
    state.sched.load_state_dict(ckpt["scheduler"])
    state.epoch, state.step, state.wall0 = ckpt["epoch"], ckpt["step"], ckpt["wall_s"]


def save_checkpoint(state: TrainState, cfg: VaeConfig, out_dir: str, wall: float) -> None:
    """checkpoints/last.pt (atomically) and the config beside it, after epoch ``state.epoch``."""
    _atomic_torch_save(
        {
            "model": state.vae.state_dict(),
            "optimizer": state.opt.state_dict(),
            "scheduler": state.sched.state_dict(),
            "epoch": state.epoch,
            "step": state.step,
            "wall_s": wall,
            "config": to_dict(cfg),
        },
        os.path.join(out_dir, "checkpoints", "last.pt"),
    )
    _save_yaml(cfg, os.path.join(out_dir, "checkpoints", "config.yaml"))


# ------------------------------------------------------------------ one epoch
def train_epoch(
    state: TrainState,
    cfg: VaeConfig,
    train_set: WindowSet,
    schedule: Schedule,
    epoch: int,
    progress: bool = True,
    interactive: bool = False,
) -> dict:
    """One pass over windows centred every ``cfg.train.center_stride`` frames from a random phase,
    in a random order (both seeded from (seed, epoch)); returns the loss terms averaged over the
    windows seen. Advances ``state.step`` and ``state.beta``."""
    from tqdm import tqdm

    vae, opt, sched = state.vae, state.opt, state.sched
    vae.train()
    rng = np.random.default_rng([cfg.train.seed, epoch])
    torch.manual_seed(cfg.train.seed * 100_003 + epoch)
    g, lo, hi = train_set.centers(cfg.train.center_stride, int(rng.integers(cfg.train.center_stride)))
    order = rng.permutation(g.size)
    sums = dict.fromkeys(LOSS_TERMS, 0.0)
    n_seen = 0
    bar = tqdm(
        total=schedule.steps_per_epoch,
        desc=f"epoch {epoch + 1}/{cfg.train.epochs}",
        disable=not progress,
        mininterval=0.5 if interactive else 60.0,
        leave=interactive,
        dynamic_ncols=True,
    )
    for b in range(schedule.steps_per_epoch):
        sel = order[b * cfg.train.batch_size : (b + 1) * cfg.train.batch_size]
        if sel.size == 0:
            break
        x = torch.from_numpy(train_set.gather(g[sel], lo[sel], hi[sel]))
        state.beta = cyclical_beta(
            state.step, schedule.total_steps, cfg.loss.beta_max, cfg.loss.kl_cycles, cfg.loss.kl_ratio
        )
        out, mu, logvar = vae(x)
        terms = vae_loss(out, vae.targets(x), mu, logvar, vae.layout, cfg.loss, state.beta)
        if not torch.isfinite(terms.total):
            raise FloatingPointError(
                f"loss is {float(terms.total)} at epoch {epoch + 1} step {state.step} (recon {float(terms.recon)}, "
                f"kl {float(terms.kl)}): the learning rate {sched.get_last_lr()[0]:.2g} is probably too high, "
                f"or the data has a joint with zero variance"
            )
        opt.zero_grad(set_to_none=True)
        terms.total.backward()
        opt.step()
        sched.step()
        state.step += 1
        state.warmup(cfg, schedule)
        items = terms.items()
        for k in sums:
            sums[k] += items[k] * x.shape[0]
        n_seen += x.shape[0]
        bar.update(1)
        bar.set_postfix(recon=f"{items['recon']:.4f}", kl=f"{items['kl']:.1f}", beta=f"{state.beta:.4f}", refresh=False)
    bar.close()
    return {k: v / max(n_seen, 1) for k, v in sums.items()}


def epoch_row(state: TrainState, train_means: dict, val: dict, epoch_s: float, wall: float) -> dict:
    """The train_log.csv row (unformatted) of the epoch that ``state`` has just finished."""
    return {
        "epoch": state.epoch,
        "step": state.step,
        "lr": state.sched.get_last_lr()[0],
        "beta": state.beta,
        "train_loss": train_means["total"],
        "train_recon": train_means["recon"],
        "train_rot": train_means["rot"],
        "train_q": train_means["q"],
        "train_dq": train_means["dq"],
        "train_kl": train_means["kl"],
        "val_recon": val["recon"],
        "val_rot": val["rot"],
        "val_q": val["q"],
        "val_dq": val["dq"],
        "val_kl": val["kl"],
        "epoch_s": round(epoch_s, 2),
        "wall_s": round(wall, 1),
    }


def record_epoch(log_path: str, rows: list[dict], last: dict, writer) -> None:
    """Append ``last`` to ``rows``, rewrite train_log.csv and add the TensorBoard scalars."""
    rows.append({k: _fmt(v) for k, v in last.items()})
    _write_log(log_path, rows)
    for k in ("train_loss", "train_recon", "train_kl", "val_recon", "val_kl", "lr", "beta"):
        writer.add_scalar(k.replace("_", "/", 1), last[k], last["epoch"])
    writer.flush()


# ------------------------------------------------------------------ the run
def train(
    cfg: VaeConfig,
    out_dir: str = DEFAULT_OUT,
    *,
    resume: bool = False,
    train_source: ClipSource | None = None,
    val_source: ClipSource | None = None,
    test_sources: dict[str, ClipSource] | None = None,
    command: str = "",
    progress: bool = True,
    export: bool = True,
    evaluate_tests: bool = True,
    stop_after: int = 0,
) -> TrainResult:
    """Train (or resume) a VAE into ``out_dir``. Sources default to the paths in ``cfg.data``.

    ``stop_after``: run at most this many epochs in this call (0: up to ``cfg.train.epochs``); the
    schedule still spans ``cfg.train.epochs``, so a later ``resume`` continues it exactly.
    """
    t_start = time.monotonic()
    torch.set_num_threads(cfg.train.threads)
    torch.manual_seed(cfg.train.seed)  # NOTE: before build_state, whose initial weights it seeds
    robot = get_robot(cfg.robot)
    os.makedirs(os.path.join(out_dir, "checkpoints"), exist_ok=True)
    ckpt = read_checkpoint(os.path.join(out_dir, "checkpoints", "last.pt"), cfg) if resume else None
    write_run_files(cfg, out_dir, command, resume)

    data = load_data(cfg, train_source, val_source)
    schedule = Schedule.for_run(cfg, data.train_set)
    # statistics come from the training clips, or the checkpoint's model when resuming
    state = build_state(cfg, len(robot.upper_joint_names), data.train_clips, schedule)
    log_path = os.path.join(out_dir, "train_log.csv")
    rows: list[dict] = []
    if ckpt is not None:
        restore_checkpoint(state, ckpt)
        rows = _read_log(log_path, state.epoch)
    epoch0 = state.epoch
    n_params = count_parameters(state.vae)

    from torch.utils.tensorboard import SummaryWriter

    tb_dir = os.path.join(out_dir, "tb")
    writer = SummaryWriter(tb_dir)
    interactive = sys.stderr.isatty()
    print(
        f"[vae] {len(data.train_clips)} train clips ({data.train_set.frames.shape[0]} frames), "
        f"{len(data.val_clips)} val clips; window 2x{cfg.model.window_half}+1 frames every {data.train_set.stride} "
        f"source frames; {n_params} parameters; {cfg.train.epochs} epochs x {schedule.steps_per_epoch} steps of "
        f"{cfg.train.batch_size}" + (f"; resuming after epoch {epoch0}" if ckpt is not None else ""),
        flush=True,
    )
    print(f"[vae] TensorBoard: tensorboard --logdir {tb_dir}", flush=True)

    stopped_by_budget = False
    last: dict = rows[-1] if rows else {}
    last_epoch = min(cfg.train.epochs, epoch0 + stop_after) if stop_after else cfg.train.epochs
    for epoch in range(epoch0, last_epoch):
        t_epoch = time.monotonic()
        train_means = train_epoch(state, cfg, data.train_set, schedule, epoch, progress, interactive)
        val = (
            evaluate(state.vae, data.val_set, cfg, data.eval_every)
            if data.val_set is not None
            else dict.fromkeys(LOSS_TERMS, float("nan"))
        )
        state.epoch = epoch + 1
        wall = state.wall0 + time.monotonic() - t_start
        last = epoch_row(state, train_means, val, time.monotonic() - t_epoch, wall)
        record_epoch(log_path, rows, last, writer)
        save_checkpoint(state, cfg, out_dir, wall)
        print(
            f"[vae] epoch {epoch + 1}/{cfg.train.epochs}: train recon {last['train_recon']:.5f} kl "
            f"{last['train_kl']:.2f} | val recon {last['val_recon']:.5f} kl {last['val_kl']:.2f} | "
            f"beta {state.beta:.4f} lr {last['lr']:.2e} | {last['epoch_s']:.0f} s (total {wall / 60:.1f} min)",
            flush=True,
        )
        if cfg.train.max_minutes and wall >= 60.0 * cfg.train.max_minutes:
            stopped_by_budget = epoch + 1 < cfg.train.epochs
            if stopped_by_budget:
                print(
                    f"[vae] wall-clock budget of {cfg.train.max_minutes} min reached after epoch {epoch + 1}",
                    flush=True,
                )
            break
    writer.close()
    result = TrainResult(
        out_dir,
        int(last.get("epoch", epoch0)),
        state.step,
        state.wall0 + time.monotonic() - t_start,
        n_params,
        stopped_by_budget,
        {k: float(v) for k, v in last.items()},
    )
    publish(state.vae, cfg, out_dir, command, result, data, test_sources, export, evaluate_tests)
    return result


# ------------------------------------------------------------------ export and results
def publish(
    vae: MotionVAE,
    cfg: VaeConfig,
    out_dir: str,
    command: str,
    result: TrainResult,
    data: RunData,
    test_sources: dict[str, ClipSource] | None = None,
    export: bool = True,
    evaluate_tests: bool = True,
) -> None:
    """With ``export``: vae.pt, the ONNX pair with its metadata and the parity check
    (``result.parity``); with ``evaluate_tests``: ``result.evaluation`` on the training windows and
    the test sets; with ``export`` again: curves.png, results.md and result.json."""
    if export:
        _finish(vae, cfg, get_robot(cfg.robot), out_dir, command, result, data.val_set or data.train_set)
    if evaluate_tests:
        result.evaluation = _evaluate_sets(vae, cfg, data.train_set, test_sources, data.eval_every)
    if export:
        from top_policies.vae.figures import plot_curves
        from top_policies.vae.results import write_results

        plot_curves(os.path.join(out_dir, "train_log.csv"), os.path.join(out_dir, "curves.png"))
        write_results(os.path.join(out_dir, "results.md"), cfg, result)
        _save_result(out_dir, result)


def _save_result(out_dir: str, result: TrainResult) -> None:
    import json

    with open(os.path.join(out_dir, "result.json"), "w", encoding="utf-8") as f:
        json.dump(dataclasses.asdict(result), f, indent=1, default=float)
        f.write("\n")


def evaluate_only(out_dir: str = DEFAULT_OUT, test_sources: dict[str, ClipSource] | None = None) -> TrainResult:
    """Re-evaluate a finished model (vae.pt, config.yaml, result.json) on the data sets of its config
    and rewrite results.md, e.g. once the evaluation bags exist."""
    import json

    from top_policies.vae.export import parity_error
    from top_policies.vae.results import write_results

    cfg = load_yaml(VaeConfig, os.path.join(out_dir, "config.yaml"))
    torch.set_num_threads(cfg.train.threads)
    robot = get_robot(cfg.robot)
    with open(os.path.join(out_dir, "result.json"), encoding="utf-8") as f:
        result = TrainResult(**json.load(f))
    vae = MotionVAE(cfg.model, len(robot.upper_joint_names))
    vae.load_state_dict(torch.load(os.path.join(out_dir, "vae.pt"), map_location="cpu", weights_only=False)["model"])
    data = load_data(cfg)
    result.evaluation = _evaluate_sets(vae, cfg, data.train_set, test_sources, data.eval_every)
    result.parity = parity_error(vae, out_dir, _parity_probe(data.val_set or data.train_set))
    write_results(os.path.join(out_dir, "results.md"), cfg, result)
    _save_result(out_dir, result)
    return result


def _parity_probe(windows: WindowSet) -> np.ndarray:
    """Up to 256 windows spread over ``windows``, for the ONNX parity check."""
    g, lo, hi = windows.centers(max(1, windows.frames.shape[0] // 256))
    return windows.gather(g[:256], lo[:256], hi[:256])


def _finish(vae, cfg, robot, out_dir, command, result: TrainResult, windows: WindowSet) -> None:
    from top_policies.vae.export import export_model, parity_error

    torch.save(
        {
            "model": vae.state_dict(),
            "config": to_dict(cfg),
            "epochs": result.epochs_done,
            "steps": result.steps,
            "parameters": result.parameters,
        },
        os.path.join(out_dir, "vae.pt"),
    )
    export_model(vae, cfg, robot, out_dir, command)
    result.parity = parity_error(vae, out_dir, _parity_probe(windows))


def _evaluate_sets(vae, cfg: VaeConfig, train_set: WindowSet, test_sources, every: int) -> dict:
    robot = get_robot(cfg.robot)
    stride = train_set.stride
    out = {"train": evaluate(vae, train_set, cfg, every) | {"clips": int(train_set.lengths.size)}}
    for name, spec in cfg.data.test.items():
        src = (test_sources or {}).get(name)
        if src is None and not source_available(spec):
            out[name] = {"missing": spec}
            continue
        clips: list[ClipArrays] = load_source(src or source_for(spec), robot.upper_joint_names, cfg.data.source_period)
        ws = WindowSet(clips, cfg.model.window_half, stride)
        out[name] = evaluate(vae, ws, cfg, every) | {"clips": len(clips)}
    return out


# ------------------------------------------------------------------ command line
def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", help="YAML config (keys of VaeConfig); defaults are the shipped model")
    p.add_argument("--out", default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT})")
    p.add_argument("--resume", action="store_true", help="continue from <out>/checkpoints/last.pt")
    p.add_argument("--epochs", type=int, help="override train.epochs")
    p.add_argument("--seed", type=int, help="override train.seed")
    p.add_argument("--window", type=int, help="override model.window_half (W, control periods each side)")
    p.add_argument("--latent", type=int, help="override model.latent_dim")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--evaluate-only",
        action="store_true",
        help="re-evaluate the finished model in --out on its config's data sets; rewrite results.md",
    )


def resolve_config(args: argparse.Namespace) -> VaeConfig:
    """Defaults <- --config <- checkpoint (with --resume, when no --config) <- flags."""
    ckpt_cfg = os.path.join(args.out, "checkpoints", "config.yaml")
    if args.config:
        cfg = load_yaml(VaeConfig, args.config)
    elif args.resume and os.path.isfile(ckpt_cfg):
        cfg = load_yaml(VaeConfig, ckpt_cfg)
    else:
        cfg = VaeConfig()
    d = to_dict(cfg)
    for flag, (section, key) in {
        "epochs": ("train", "epochs"),
        "seed": ("train", "seed"),
        "window": ("model", "window_half"),
        "latent": ("model", "latent_dim"),
    }.items():
        v = getattr(args, flag)
        if v is not None:
            d[section][key] = v
    return from_dict(VaeConfig, d)


def run_args(args: argparse.Namespace, command: str) -> int:
    if args.evaluate_only:
        r = evaluate_only(args.out)
        print(f"[vae] evaluated: {sorted(r.evaluation)}; results in {os.path.join(args.out, 'results.md')}")
        return 0
    cfg = resolve_config(args)
    r = train(cfg, args.out, resume=args.resume, command=command, progress=not args.no_progress)
    print(
        f"[vae] done: {r.epochs_done} epochs, {r.steps} steps, {r.wall_s / 60:.1f} min; "
        f"parity {r.parity:.2e}; results in {os.path.join(args.out, 'results.md')}",
        flush=True,
    )
    return 0


def register(subparsers) -> None:
    """Add ``vae`` and ``vae-sensitivity`` to the subparsers of ``top train``."""
    p = subparsers.add_parser("vae", help="train the beta-VAE motion prior, export ONNX, evaluate")
    add_arguments(p)
    p.set_defaults(func=lambda a: run_args(a, shlex.join([os.path.basename(sys.argv[0])] + sys.argv[1:])))
    from top_policies.vae.sensitivity import add_arguments as add_sens
    from top_policies.vae.sensitivity import run_args as run_sens

    s = subparsers.add_parser("vae-sensitivity", help="W / latent sensitivity table at a reduced budget")
    add_sens(s)
    s.set_defaults(func=run_sens)


def main(argv: list[str] | None = None, command: str = "") -> int:
    """``top train vae`` as a function: ``main(["--epochs", "3", "--out", "/tmp/vae"])``.

    ``command``: the command line to record (default: ``top train vae`` + argv).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    p = argparse.ArgumentParser(prog="top train vae", description=__doc__.split("\n\n")[0])
    add_arguments(p)
    args = p.parse_args(argv)
    return run_args(args, command or shlex.join(["top", "train", "vae"] + argv))


if __name__ == "__main__":
    sys.exit(
        main(command=shlex.join([os.path.basename(sys.executable), "-m", "top_policies.vae.train"] + sys.argv[1:]))
    )


__all__ = ["TrainResult", "evaluate", "evaluate_only", "main", "register", "train"]

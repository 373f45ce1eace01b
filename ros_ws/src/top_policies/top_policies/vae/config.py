"""Typed configuration of the motion-prior VAE (frozen dataclasses; unknown keys are errors).

The defaults are the shipped model: W = 30 control periods each side (61 frames, 1.2 s),
64-d latent, about 0.8 M parameters, beta_max 0.002 on 7 cycles, Adam 3e-3, batch 512.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from top_core.config import check_range
from top_core.errors import ConfigError
from top_core.retiming import FRAME_PERIOD


@dataclass(frozen=True)
class ModelConfig:
    window_half: int = 30  # W, control periods each side of the centre frame
    latent_dim: int = 64
    channels: tuple[int, ...] = (64, 128, 192, 192)  # the four conv layers of the encoder (mirrored in the decoder)
    first_kernel: int = 5  # stride-1 first/last conv; the others are kernel 4, stride 2

    def __post_init__(self):
        check_range("model.window_half", self.window_half, 4, 500)  # 9 frames: three stride-2 layers
        check_range("model.latent_dim", self.latent_dim, 1, 4096)
        if len(self.channels) != 4 or not all(c >= 1 for c in self.channels):
            raise ConfigError(f"model.channels={list(self.channels)} must be four positive integers")
        if self.first_kernel % 2 != 1:
            raise ConfigError(f"model.first_kernel={self.first_kernel} must be odd (length-preserving)")


@dataclass(frozen=True)
class LossConfig:
    # Reconstruction = w_rot * MSE(R_hat, R) + w_q * MSE(q_hat, q) + w_dq * MSE(dq_hat, dq), q and dq
    # in normalised units (per joint z-scores) so that joints with small ranges count as much as
    # the shoulders. Velocities get half weight: they are largely implied by the positions of
    # the window, and the finite-difference velocities of the source are noisier.
    w_rot: float = 1.0
    w_q: float = 1.0
    w_dq: float = 0.5
    beta_max: float = 0.002  # KL weight at the top of each cycle
    kl_cycles: int = 7  # cyclical annealing (Fu et al. 2019): number of cycles over training
    kl_ratio: float = 0.5  # fraction of each cycle spent ramping beta from 0 to beta_max

    def __post_init__(self):
        for name in ("w_rot", "w_q", "w_dq", "beta_max"):
            check_range(f"loss.{name}", getattr(self, name), 0.0, 1e3)
        check_range("loss.kl_cycles", self.kl_cycles, 1, 1000)
        check_range("loss.kl_ratio", self.kl_ratio, 1e-6, 1.0)


@dataclass(frozen=True)
class TrainConfig:
    epochs: int = 60
    batch_size: int = 512
    # NOTE: the paper's Adam lr is 3e-3. In our budget (~0.01 % of its epochs) 3e-3 loses what a
    # cycle learned at every warm restart (val recon 1.01 after cycle 1, 1.09 after cycle 2 of the
    # aborted run kept in models/vae/aborted_lr3e-3_train_log.csv) and learns slower in short probes,
    # so the shipped model uses a 1e-3 peak. The schedule is otherwise the paper's shape.
    lr: float = 1e-3
    lr_min: float = 1e-5  # floor of CosineAnnealingWarmRestarts (one restart per KL cycle)
    # NOTE: Adam at 3e-3 from a random init moves every weight by ~lr per step, which scrambles the
    # conv features within ~20 steps: the decoder then learns the mean pose and the latent path dies
    # (recon stuck at the variance, KL -> 0). A linear warmup of the first steps avoids it, and a
    # shorter one after each warm restart keeps the restart from undoing the previous cycle.
    warmup_steps: int = 200  # linear warmup from random init
    restart_warmup: float = 0.1  # linear warmup over this fraction of every later cycle
    seed: int = 0
    threads: int = 2  # torch intra-op threads (the target machine has 2 cores)
    val_fraction: float = 0.1  # clips of the training set held out for validation
    center_stride: int = 2  # an epoch visits every n-th source frame as a window centre (random phase)
    max_minutes: float = 0.0  # wall-clock budget; stop after the epoch that crosses it (0: none)
    max_batches_per_epoch: int = 0  # cap on steps per epoch (0: the whole set); for smoke tests
    eval_stride: int = 0  # evaluation window centres every n source frames (0: every control period)

    def __post_init__(self):
        check_range("train.epochs", self.epochs, 1, 1_000_000)
        check_range("train.batch_size", self.batch_size, 1, 1 << 20)
        check_range("train.lr", self.lr, 1e-8, 1.0)
        check_range("train.lr_min", self.lr_min, 0.0, self.lr)
        check_range("train.warmup_steps", self.warmup_steps, 0, 1 << 30)
        check_range("train.restart_warmup", self.restart_warmup, 0.0, 1.0)
        check_range("train.threads", self.threads, 1, 256)
        check_range("train.val_fraction", self.val_fraction, 0.0, 0.9)
        check_range("train.center_stride", self.center_stride, 1, 100)
        check_range("train.max_minutes", self.max_minutes, 0.0, 1e6)
        check_range("train.max_batches_per_epoch", self.max_batches_per_epoch, 0, 1 << 30)
        check_range("train.eval_stride", self.eval_stride, 0, 1000)


@dataclass(frozen=True)
class DataConfig:
    # Data sources: a rosbag2 motion bag, "generator:SET/SPLIT/N/SEED" to draw N clips straight from
    # top_motion's generator, or "synthetic:N/FRAMES/SEED[/SPEED]" sinusoids (tests, dry runs).
    train: str = "cache/datasets/M_train"  # bag(s) of the training split (``top dataset generate``)
    val: str = ""  # validation clips; empty: hold out train.val_fraction of train
    test: dict = field(default_factory=lambda: {"M": "bags/eval_M", "T": "bags/eval_T"})
    source_period: float = FRAME_PERIOD  # s between source frames
    control_period: float = 0.02  # s between window frames
    max_clips: int = 0  # use only the first N training clips (0: all)

    def __post_init__(self):
        check_range("data.source_period", self.source_period, 1e-4, 1.0)
        check_range("data.control_period", self.control_period, 1e-4, 1.0)
        check_range("data.max_clips", self.max_clips, 0, 1 << 30)


@dataclass(frozen=True)
class VaeConfig:
    model: ModelConfig = field(default_factory=ModelConfig)
    loss: LossConfig = field(default_factory=LossConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    data: DataConfig = field(default_factory=DataConfig)
    robot: str = "unitree_g1"

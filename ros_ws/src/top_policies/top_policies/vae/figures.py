"""Figures of the motion prior: training curves and the latent interpolation (matplotlib, Agg)."""

from __future__ import annotations

import csv
from collections.abc import Sequence

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_curves(log_csv: str, png: str) -> None:
    """Reconstruction, KL, beta and learning rate per epoch from train_log.csv."""
    with open(log_csv, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return
    col = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
    plt = _plt()
    fig, ax = plt.subplots(1, 3, figsize=(12, 3.4))
    e = col["epoch"]
    ax[0].semilogy(e, col["train_recon"], label="train (sampled z)")
    ax[0].semilogy(e, col["val_recon"], label="val (posterior mean)")
    ax[0].set_title("reconstruction")
    ax[0].legend()
    ax[1].plot(e, col["train_kl"], label="train")
    ax[1].plot(e, col["val_kl"], label="val")
    ax[1].set_title("KL (nats, summed over latent)")
    ax[1].legend()
    ax[2].plot(e, col["beta"], label="beta (end of epoch)")
    ax2 = ax[2].twinx()
    ax2.semilogy(e, col["lr"], color="tab:red", label="lr")
    ax[2].set_title("beta and learning rate")
    ax[2].legend(loc="lower left", fontsize=7)
    ax2.legend(loc="lower right", fontsize=7)
    for a in ax:
        a.set_xlabel("epoch")
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)


def plot_latent_interpolation(
    encoder,
    decoder,
    window_a: np.ndarray,
    window_b: np.ndarray,
    joint_names: Sequence[str],
    joints: Sequence[str],
    png: str,
    labels: tuple[str, str] = ("M", "T"),
    title: str = "",
) -> dict:
    """Encode two raw windows, decode the 50 % interpolation of their latents, plot q of ``joints``.

    ``encoder``/``decoder``: objects with ``encode(window)`` / ``decode(z)`` (the runtimes).
    Returns the latents and the decoded midpoint.
    """
    lay = encoder.layout
    za, zb = encoder.encode(window_a), encoder.encode(window_b)
    zm = 0.5 * (za + zb)
    mid, rec_a, rec_b = decoder.decode(zm), decoder.decode(za), decoder.decode(zb)
    cp = encoder.control_period
    t = (np.arange(window_a.shape[0]) - encoder.window_half) * cp
    plt = _plt()
    fig, axes = plt.subplots(1, len(joints), figsize=(4 * len(joints), 3.4), squeeze=False)
    for ax, name in zip(axes[0], joints, strict=True):
        j = list(joint_names).index(name)
        ax.plot(t, window_a[:, lay.q][:, j], color="tab:blue", lw=2, label=f"{labels[0]} window")
        ax.plot(t, rec_a[:, lay.out_q][:, j], color="tab:blue", lw=1, ls=":", label=f"{labels[0]} reconstruction")
        ax.plot(t, window_b[:, lay.q][:, j], color="tab:orange", lw=2, label=f"{labels[1]} window")
        ax.plot(t, rec_b[:, lay.out_q][:, j], color="tab:orange", lw=1, ls=":", label=f"{labels[1]} reconstruction")
        ax.plot(t, mid[:, lay.out_q][:, j], color="tab:green", lw=2, ls="--", label="decode(0.5 z_M + 0.5 z_T)")
        ax.set_title(name.replace("_joint", ""))
        ax.set_xlabel("time from window centre (s)")
        ax.set_ylabel("q (rad)")
    axes[0][0].legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)
    return {"z_a": za, "z_b": zb, "z_mid": zm, "mid": mid}


def interpolation_figure(
    model_dir: str = "models/vae",
    sets: dict[str, str] | None = None,
    png: str = "docs/figures/vae_latent_interpolation.png",
    joints: Sequence[str] | None = None,
) -> dict:
    """The latent interpolation figure from the first clip of each of two sets (default: eval_M, eval_T).

    The window of each clip is centred on its fastest frame (largest joint speed), where the two
    sets differ most. Sources are config strings (bag path, ``generator:...``, ``synthetic:...``).
    ``joints``: the joints plotted (default: the robot's ``plot_joints``).
    """
    from top_core.robots import get_robot
    from top_policies.vae.data import as_clip_arrays, source_for
    from top_policies.vae.features import build_frames, clip_windows, window_stride
    from top_policies.vae.runtime import DecoderRuntime, EncoderRuntime

    sets = sets or {"M": "bags/eval_M", "T": "bags/eval_T"}
    enc, dec = EncoderRuntime(model_dir), DecoderRuntime(model_dir)
    robot = get_robot()
    names = robot.upper_joint_names
    joints = robot.plot_joints if joints is None else joints
    stride = window_stride(enc.control_period, float(enc.meta.get("source_period", 0.01)))
    wins, labels, ids = [], [], []
    for label, spec in sets.items():
        clip = as_clip_arrays(source_for(spec)()[0], names)
        centre = int(np.argmax(np.abs(clip.dq).max(axis=1)))
        wins.append(clip_windows(build_frames(clip.q, clip.dq), enc.window_half, stride, np.array([centre]))[0])
        labels.append(label)
        ids.append(f"{clip.source_id} @ {centre * clip.dt:.2f} s")
    title = f"decode(0.5 z_{labels[0]} + 0.5 z_{labels[1]}): {ids[0]}  |  {ids[1]}"
    return plot_latent_interpolation(
        enc,
        dec,
        wins[0].astype(np.float32),
        wins[1].astype(np.float32),
        names,
        joints,
        png,
        (labels[0], labels[1]),
        title,
    )


if __name__ == "__main__":
    import sys

    interpolation_figure(*(sys.argv[1:2] or ["models/vae"]))

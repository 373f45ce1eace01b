"""`top train vae-sensitivity`: the window / latent sensitivity table at a reduced budget.

The paper's table shape: W = 15 / 30 / 60 frames at latent 64, and latent 32 / 64 / 128 at
W = 30 (the W = 30, latent 64 run is shared: five runs). Every run gets the same number of
optimiser steps (the whole KL/lr schedule compressed into them), so the rows differ only in
the model, not in the data seen. Writes ``docs/vae_sensitivity.md``; run folders go to
``runs/vae_sensitivity/`` (not committed).

    from top_policies.vae.sensitivity import run_sensitivity
    run_sensitivity("docs/vae_sensitivity.md", steps=126)
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import time

from top_core.config import from_dict, load_yaml, to_dict
from top_core.robots import get_robot
from top_policies.vae.config import VaeConfig
from top_policies.vae.data import ClipSource, source_available, source_for

WINDOWS = (15, 30, 60)
LATENTS = (32, 64, 128)
BASE_W, BASE_LATENT = 30, 64


def _cached(source: ClipSource) -> ClipSource:
    box: list = []

    def load():
        if not box:
            box.append(list(source()))
        return box[0]

    return load


def run_sensitivity(
    out_md: str = "docs/vae_sensitivity.md",
    *,
    base: VaeConfig | None = None,
    steps: int = 126,
    epochs: int = 7,
    work_dir: str = "runs/vae_sensitivity",
    train_source: ClipSource | None = None,
    test_sources: dict[str, ClipSource] | None = None,
    max_minutes: float = 10.0,
    eval_stride: int = 6,
    progress: bool = False,
    command: str = "",
) -> list[dict]:
    """Train the five (W, latent) variants for ``steps`` steps each; write the markdown table."""
    from top_policies.vae.train import train

    base = base or VaeConfig()
    train_source = _cached(train_source or source_for(base.data.train))
    tests = {}
    for name, spec in base.data.test.items():
        src = (test_sources or {}).get(name)
        if src is None and source_available(spec):
            src = source_for(spec)
        if src is not None:
            tests[name] = _cached(src)
    variants = [(w, BASE_LATENT) for w in WINDOWS] + [(BASE_W, lat) for lat in LATENTS if lat != BASE_LATENT]
    per_epoch = max(1, steps // epochs)
    rows = []
    for w, lat in variants:
        d = to_dict(base)
        d["model"].update(window_half=w, latent_dim=lat)
        d["train"].update(
            epochs=epochs,
            max_batches_per_epoch=per_epoch,
            max_minutes=max_minutes,
            eval_stride=eval_stride,
            warmup_steps=min(base.train.warmup_steps, max(1, steps // 8)),
        )
        d["data"]["test"] = {k: v for k, v in d["data"]["test"].items() if k in tests}
        cfg = from_dict(VaeConfig, d)
        t0 = time.monotonic()
        r = train(
            cfg,
            os.path.join(work_dir, f"W{w}_z{lat}"),
            train_source=train_source,
            test_sources=tests,
            progress=progress,
            export=False,
            evaluate_tests=True,
        )
        rows.append(
            {
                "W": w,
                "latent": lat,
                "parameters": r.parameters,
                "steps": r.steps,
                "minutes": (time.monotonic() - t0) / 60,
                "budget_stop": r.stopped_by_budget,
                "val_recon": r.last.get("val_recon", float("nan")),
                "eval": r.evaluation,
            }
        )
        print(f"[vae-sensitivity] W={w} latent={lat}: {r.steps} steps, {rows[-1]['minutes']:.1f} min", flush=True)
    write_markdown(out_md, rows, base, steps, command, list(tests), eval_stride)
    return rows


def _cell(e: dict, key: str, nd: int = 4) -> str:
    return "-" if e is None or key not in e else f"{e[key]:.{nd}f}"


def write_markdown(
    path: str, rows: list[dict], base: VaeConfig, steps: int, command: str, tests: list[str], eval_stride: int = 6
) -> None:
    head = (
        "| W (frames each side) | window (s) | latent | parameters | steps | wall (min) | train recon | val recon | "
        + " | ".join(f"{t} recon | {t} KL" for t in tests)
        + " |"
    )
    sep = "|" + "---:|" * (8 + 2 * len(tests))
    cp = base.data.control_period

    def line(r: dict) -> str:
        ev = r["eval"]
        cells = [
            str(r["W"]),
            f"{2 * r['W'] * cp:.1f}",
            str(r["latent"]),
            f"{r['parameters']:,}",
            str(r["steps"]),
            f"{r['minutes']:.1f}" + (" (cut)" if r["budget_stop"] else ""),
            _cell(ev.get("train"), "recon"),
            f"{r['val_recon']:.4f}",
        ]
        for t in tests:
            cells += [_cell(ev.get(t), "recon"), _cell(ev.get(t), "kl", 1)]
        return "| " + " | ".join(cells) + " |"

    by_w = [r for r in rows if r["latent"] == BASE_LATENT]
    by_z = sorted([r for r in rows if r["W"] == BASE_W], key=lambda r: r["latent"])
    robot = get_robot(base.robot)
    text = [
        "# Motion-prior VAE: window and latent sensitivity",
        "",
        f"Generated by `{command or 'top train vae-sensitivity'}` (`top_policies.vae.sensitivity`). "
        f"Robot {robot.name}, {len(robot.upper_joint_names)} upper-body joints; training data `{base.data.train}`.",
        "",
        f"**Reduced budget**: every run takes the same {steps} optimiser steps of batch {base.train.batch_size} "
        f"(the full cyclical-KL and cosine-restart schedule compressed into them, lr warmup over the first "
        f"{min(base.train.warmup_steps, max(1, steps // 8))}), against the shipped model's "
        f"full run (`models/vae/results.md`) and the paper's 30,000 epochs. The numbers rank the variants at "
        "equal data; they are not converged losses.",
        "",
        "Losses: deterministic (posterior mean) reconstruction, recon = w_rot * rot + w_q * q + w_dq * dq in "
        "normalised joint units, and KL summed over latent dimensions (so it grows with the latent size), over "
        f"windows centred every {eval_stride} source frames ({eval_stride * base.data.source_period:.2f} s) of "
        "every clip. `val` is held out from the training clips; the test columns are the evaluation bags. "
        "Recon is a per-element mean, so rows with different W compare directly.",
        "",
        "## Window half-length W (latent 64)",
        "",
        head,
        sep,
        *[line(r) for r in by_w],
        "",
        f"## Latent size (W = {BASE_W})",
        "",
        head,
        sep,
        *[line(r) for r in by_z],
        "",
    ]
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(text))


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", help="base YAML config (VaeConfig keys)")
    p.add_argument("--out", default="docs/vae_sensitivity.md", help="markdown output")
    p.add_argument("--work", default="runs/vae_sensitivity", help="folder for the runs' logs and checkpoints")
    p.add_argument("--steps", type=int, default=126, help="optimiser steps per run")
    p.add_argument("--epochs", type=int, default=7, help="epochs the steps are split into (one KL cycle each)")
    p.add_argument("--threads", type=int, help="torch threads")
    p.add_argument("--batch-size", type=int, help="override train.batch_size (smaller: more steps per minute)")
    p.add_argument("--max-minutes", type=float, default=10.0, help="wall-clock cap per run")


def run_args(args: argparse.Namespace, command: str = "") -> int:
    base = load_yaml(VaeConfig, args.config) if args.config else VaeConfig()
    d = to_dict(base)
    if args.threads:
        d["train"]["threads"] = args.threads
    if args.batch_size:
        d["train"]["batch_size"] = args.batch_size
    base = from_dict(VaeConfig, d)
    run_sensitivity(
        args.out,
        base=base,
        steps=args.steps,
        epochs=args.epochs,
        work_dir=args.work,
        max_minutes=args.max_minutes,
        progress=sys.stderr.isatty(),
        command=command or shlex.join([os.path.basename(sys.argv[0])] + sys.argv[1:]),
    )
    return 0


def main(argv: list[str] | None = None, command: str = "") -> int:
    p = argparse.ArgumentParser(prog="top train vae-sensitivity", description=__doc__.split("\n\n")[0])
    add_arguments(p)
    argv = list(sys.argv[1:] if argv is None else argv)
    return run_args(p.parse_args(argv), command or shlex.join(["top", "train", "vae-sensitivity"] + argv))


if __name__ == "__main__":
    sys.exit(
        main(
            command=shlex.join([os.path.basename(sys.executable), "-m", "top_policies.vae.sensitivity"] + sys.argv[1:])
        )
    )

"""A few-iteration training run on synthetic clips: files, logs, resume, CLI."""

import argparse
import csv
import math
import os

import pytest
import torch
import yaml

from top_core.config import from_dict
from top_core.errors import ConfigError
from top_policies.vae import train as train_mod
from top_policies.vae.config import VaeConfig
from top_policies.vae.data import source_for

torch.set_num_threads(1)

TINY = {
    "model": {"window_half": 4, "latent_dim": 8, "channels": [8, 8, 8, 8]},
    "train": {"epochs": 4, "batch_size": 32, "threads": 1, "max_batches_per_epoch": 3},
    "data": {"train": "synthetic:6/120/0", "test": {"M": "synthetic:2/120/1", "T": "synthetic:2/120/2/2.0"}},
}
OUTPUTS = (
    "vae.pt",
    "encoder.onnx",
    "decoder.onnx",
    "metadata.json",
    "train_log.csv",
    "config.yaml",
    "command.txt",
    "curves.png",
    "results.md",
    "result.json",
    "checkpoints/last.pt",
    "checkpoints/config.yaml",
)


def tiny(**train) -> VaeConfig:
    d = {k: dict(v) for k, v in TINY.items()}
    d["train"].update(train)
    return from_dict(VaeConfig, d)


def log_rows(out):
    with open(os.path.join(out, "train_log.csv"), newline="") as f:
        return list(csv.DictReader(f))


def test_smoke_run_writes_every_output(tmp_path):
    out = str(tmp_path / "vae")
    r = train_mod.train(tiny(epochs=2), out, command="top train vae --test", progress=False)
    for name in OUTPUTS:
        assert os.path.isfile(os.path.join(out, name)), name
    rows = log_rows(out)
    assert [int(x["epoch"]) for x in rows] == [1, 2]
    assert all(float(x["train_recon"]) > 0 and float(x["val_kl"]) >= 0 for x in rows)
    assert r.steps == 6 and r.parity is not None and r.parity < 1e-5
    assert set(r.evaluation) == {"train", "M", "T"} and r.evaluation["T"]["clips"] == 2
    assert "| T | 2 |" in open(os.path.join(out, "results.md")).read()
    assert open(os.path.join(out, "command.txt")).read().strip() == "top train vae --test"
    cfg = yaml.safe_load(open(os.path.join(out, "checkpoints", "config.yaml")))
    assert cfg["model"]["window_half"] == 4 and cfg["train"]["epochs"] == 2
    again = train_mod.evaluate_only(out)  # e.g. once the evaluation bags exist
    assert again.evaluation["M"]["recon"] == pytest.approx(r.evaluation["M"]["recon"], rel=1e-5)


def test_resume_continues_exactly(tmp_path):
    a, b = str(tmp_path / "a"), str(tmp_path / "b")
    kw = dict(progress=False, evaluate_tests=False)
    train_mod.train(tiny(), a, stop_after=2, export=False, **kw)
    assert len(log_rows(a)) == 2
    train_mod.train(tiny(), a, resume=True, **kw)
    train_mod.train(tiny(), b, **kw)
    assert [r["val_recon"] for r in log_rows(a)] == [r["val_recon"] for r in log_rows(b)]
    sa = torch.load(os.path.join(a, "vae.pt"), weights_only=False)["model"]
    sb = torch.load(os.path.join(b, "vae.pt"), weights_only=False)["model"]
    assert all(torch.equal(sa[k], sb[k]) for k in sa)


def test_resume_refuses_a_different_model(tmp_path):
    out = str(tmp_path / "vae")
    with pytest.raises(ConfigError, match="no checkpoint"):
        train_mod.train(tiny(), out, resume=True, progress=False)
    train_mod.train(tiny(epochs=1), out, progress=False, export=False, evaluate_tests=False)
    d = {k: dict(v) for k, v in TINY.items()}
    d["model"]["latent_dim"] = 16
    with pytest.raises(ConfigError, match="model.latent_dim"):
        train_mod.train(from_dict(VaeConfig, d), out, resume=True, progress=False)


def test_command_line_and_register(tmp_path):
    cfg_path = tmp_path / "tiny.yaml"
    d = {k: dict(v) for k, v in TINY.items()}
    cfg_path.write_text(yaml.safe_dump(d))
    out = str(tmp_path / "cli")
    argv = ["--config", str(cfg_path), "--out", out, "--epochs", "1", "--seed", "3", "--no-progress"]
    assert train_mod.main(argv) == 0
    assert open(os.path.join(out, "command.txt")).read().startswith("top train vae --config ")
    saved = yaml.safe_load(open(os.path.join(out, "config.yaml")))
    assert saved["train"]["seed"] == 3 and saved["train"]["epochs"] == 1

    parser = argparse.ArgumentParser(prog="top train")
    train_mod.register(parser.add_subparsers(dest="what", required=True))
    args = parser.parse_args(["vae", "--window", "15", "--latent", "32", "--resume"])
    cfg = train_mod.resolve_config(args)
    assert (cfg.model.window_half, cfg.model.latent_dim, args.resume) == (15, 32, True) and callable(args.func)
    assert callable(parser.parse_args(["vae-sensitivity", "--steps", "7"]).func)


def test_synthetic_source_validates_its_spec():
    assert len(source_for("synthetic:3/50/0")()) == 3
    with pytest.raises(Exception, match="synthetic:N/FRAMES/SEED"):
        source_for("synthetic:three")


def test_warmup_scales_the_scheduled_lr():
    p = torch.nn.Parameter(torch.zeros(1))
    opt = torch.optim.Adam([p], lr=3e-3)
    sched = torch.optim.lr_scheduler.CosineAnnealingWarmRestarts(opt, T_0=1000, eta_min=3e-5)
    train_mod.apply_warmup(opt, 0, 10)
    seen = [opt.param_groups[0]["lr"]]
    for step in range(1, 15):
        opt.step()
        sched.step()
        train_mod.apply_warmup(opt, step, 10)
        seen.append(opt.param_groups[0]["lr"])
    assert seen[0] == pytest.approx(3e-4)
    assert seen[1] == pytest.approx(2 / 10 * 3e-3, rel=1e-4)
    assert seen[12] == pytest.approx(3e-3, rel=1e-3)  # cosine at step 12 of 1000: still ~3e-3
    assert all(a < b for a, b in zip(seen[:10], seen[1:10], strict=False))


def test_warmup_after_each_restart():
    p = torch.nn.Parameter(torch.zeros(1))
    opt = torch.optim.Adam([p], lr=1e-3)
    sched = torch.optim.lr_scheduler.CosineAnnealingWarmRestarts(opt, T_0=20, eta_min=0.0)
    seen = []
    for step in range(45):
        if step:
            opt.step()
            sched.step()
        train_mod.apply_warmup(opt, step, 5, period=20, restart_warmup=0.25)
        seen.append(opt.param_groups[0]["lr"])
    assert seen[0] == pytest.approx(1e-3 / 5) and seen[4] == pytest.approx(1e-3 * (1 + math.cos(math.pi * 4 / 20)) / 2)
    assert seen[20] == pytest.approx(1e-3 / 5) and seen[24] == pytest.approx(seen[4])  # 0.25 * 20 = 5 steps
    assert seen[40] == pytest.approx(1e-3 / 5)


def test_comma_joined_sources_concatenate_in_order():
    a, b = source_for("synthetic:2/40/0")(), source_for("synthetic:3/40/1")()
    both = source_for("synthetic:2/40/0, synthetic:3/40/1")()
    assert len(both) == 5
    assert [c["source_id"] for c in both] == [c["source_id"] for c in a + b]
    with pytest.raises(Exception, match="empty entry"):
        source_for("synthetic:2/40/0,")

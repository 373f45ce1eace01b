"""`top dataset` commands, and the committed bags: sizes, limits, collisions, M against T."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np
import pytest

from top_core.errors import UnknownNameError
from top_motion import dataset_cli
from top_motion.bag import MotionBag, bag_info, bag_size, load_clips
from top_motion.clip import DT
from top_motion.generator import CATEGORIES
from top_motion.kinematics import UpperBodyKinematics

ROOT = Path(__file__).resolve().parents[2]
BAGS = ROOT / "bags"


def parser():
    p = argparse.ArgumentParser(prog="top")
    dataset_cli.register(p.add_subparsers(dest="command", required=True))
    return p


def test_register_adds_generate_and_info(tmp_path, capsys):
    out = tmp_path / "bag"
    args = parser().parse_args(
        ["dataset", "generate", "--set", "T", "--out", str(out), "--clips", "2", "--seed", "5", "--split", "val"]
    )
    assert args.func(args) == 0
    assert "wrote" in capsys.readouterr().out
    info = bag_info(out)
    assert info["clips"] == 2 and info["dataset"]["set"] == "T" and info["dataset"]["split"] == "val"
    assert info["categories"] == {"overhead": 1, "conducting": 1}
    args = parser().parse_args(["dataset", "info", str(out)])
    assert args.func(args) == 0
    text = capsys.readouterr().out
    assert "clips:      2" in text and "T/val" in text
    with pytest.raises(SystemExit):
        parser().parse_args(["dataset", "generate", "--set", "Q", "--out", "x"])


def test_generate_is_reproducible_and_refuses_bad_names(tmp_path):
    a = dataset_cli.generate("M", tmp_path / "a" / "bag", 1, 3, "test")
    b = dataset_cli.generate("M", tmp_path / "b" / "bag", 1, 3, "test")
    assert a.frames == b.frames
    assert (tmp_path / "a/bag/bag.mcap").read_bytes() == (tmp_path / "b/bag/bag.mcap").read_bytes()
    with pytest.raises(UnknownNameError, match="demo"):
        dataset_cli.generate("MT", tmp_path / "c", 1, 0, "test")
    with pytest.raises(UnknownNameError, match="train"):
        dataset_cli.generate("M", tmp_path / "c", 1, 0, "eval")


def test_default_output_is_the_cache(monkeypatch, tmp_path):
    monkeypatch.setenv("TOP_ROOT", str(tmp_path))
    assert dataset_cli.default_out_dir("M", "train", 0, 400) == tmp_path / "cache/datasets/M_train_s0_n400"


# ---------------------------------------------------------------- committed bags
@pytest.fixture(scope="module")
def committed():
    assert (BAGS / "eval_M" / "metadata.yaml").is_file(), "the evaluation bags are committed under bags/"
    return {name: load_clips(BAGS / name) for name in ("eval_M", "eval_T", "demo_T")}


def test_committed_bags_have_the_promised_contents(committed):
    for name, set_name in (("eval_M", "M"), ("eval_T", "T")):
        info = bag_info(BAGS / name)
        assert info["frames"] >= 60_000, name  # 10 minutes of source motion
        assert info["dataset"]["split"] == "test" and info["dataset"]["set"] == set_name
        assert set(info["categories"]) == set(CATEGORIES[set_name])
        assert sum(c.frames for c in committed[name]) == info["frames"]
    demo = committed["demo_T"]
    assert 1 <= len(demo) <= 2 and 15.0 <= sum(c.duration for c in demo) <= 30.0
    assert all(c.source_id.startswith("T/") for c in demo)
    total = sum(bag_size(BAGS / n) for n in committed)
    assert total <= 20e6, f"bags take {total / 1e6:.1f} MB"
    readme = (BAGS / "README.md").read_text()
    assert "| `eval_M` |" in readme and "| `eval_T` |" in readme and "| `demo_T` |" in readme


def test_committed_motion_respects_limits_and_is_collision_free(committed):
    kin = UpperBodyKinematics()
    for name, clips in committed.items():
        q = np.concatenate([c.positions for c in clips])
        v = np.concatenate([c.velocities for c in clips])
        assert np.all(q >= kin.lower + 0.05 - 1e-6) and np.all(q <= kin.upper - 0.05 + 1e-6), name
        assert np.all(np.abs(v) <= 0.8 * kin.velocity_limits), name
        for c in clips:
            assert np.allclose(c.velocities, np.gradient(c.positions, DT, axis=0), rtol=0, atol=1e-9)
        hit = kin.first_collision(q, stride=7)  # a sample: the generator checked every frame
        assert hit is None, f"{name}: {hit}"


def test_committed_t_is_harder_than_m(committed):
    def peaks(name, key="peak_joint_speed"):
        return np.array([c.metadata[key] for c in committed[name]])

    assert np.percentile(peaks("eval_T"), 10) > np.percentile(peaks("eval_M"), 95)
    assert np.median(peaks("eval_T", "peak_hand_speed")) > 2.5 * np.median(peaks("eval_M", "peak_hand_speed"))
    assert np.median(peaks("eval_T", "amplitude")) > np.median(peaks("eval_M", "amplitude"))
    with MotionBag(BAGS / "eval_T") as bag:
        ids = [i["source_id"] for i in bag.clip_infos()]
    assert len(ids) == len(set(ids)) == len(committed["eval_T"])


def test_figure_exists():
    fig = ROOT / "docs" / "figures" / "dataset_M_vs_T.png"
    assert fig.is_file(), f"{fig} is committed (python -m top_motion.plots regenerates it)"
    assert fig.stat().st_size > 10_000 and os.path.getmtime(fig) > 0

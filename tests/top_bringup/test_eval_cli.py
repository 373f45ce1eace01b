"""`top eval --bag PATH`: any motion bag without --set, and the console says how many clips ran
when the bag holds fewer than --episodes asks for."""

import os
import subprocess
import sys

import pytest

from top_bringup.cli import build_parser
from top_core.errors import ConfigError

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")


def test_eval_on_a_bag_needs_no_set_and_says_how_many_clips_ran(tmp_path):
    from top_bringup.demo import first_seconds
    from top_motion.bag import load_clips, write_clips

    clip = first_seconds(load_clips(os.path.join(ROOT, "bags", "demo_T"))[0], 1.0)  # one clip of 1 s
    bag = tmp_path / "one_clip"
    write_clips(str(bag), [clip], dataset={"purpose": "test"})
    out = tmp_path / "eval"
    top = os.path.join(os.path.dirname(sys.executable), "top")
    r = subprocess.run(
        [top, "eval", "--bag", str(bag), "--controller", "fixed:0.01", "--episodes", "10", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
    )
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert f"[eval] 1 clip(s) of {bag} ran (the bag has 1 clip(s); --episodes 10 asked for more)" in r.stdout
    assert (out / "table.md").is_file()


def test_eval_without_a_set_or_a_bag_is_refused_by_name():
    args = build_parser().parse_args(["eval", "--controller", "fixed:0.01"])
    with pytest.raises(ConfigError, match="give --set M\\|T .* or --bag PATH"):
        args.func(args)


def test_pushes_payloads_and_the_encoder_swap_are_fast_mode_studies():
    from top_bringup.eval_cli import evaluate

    for kw, what in (({"push_mps": 1.0}, "push 1.0 m/s"), ({"payload_kg": 0.5}, "payload 0.5 kg")):
        with pytest.raises(ConfigError, match=f"{what}: .* fast mode only \\(drop --graph\\)"):
            evaluate("T", "fixed:0.01", [], {}, graph=True, **kw)
    with pytest.raises(ConfigError, match="--swap-top-encoder: .* fast mode only \\(drop --graph\\)"):
        evaluate("T", "top", [], {"top_encoder_swap": True}, graph=True)
    args = build_parser().parse_args(["eval", "--set", "T", "--controller", "fixed:0.01", "--push", "0.5"])
    assert args.push == 0.5

"""`top label-timing`: per-clip labels of a training bag through the command line (the stiff
stance, a two-rung ladder, two worker processes), and the refusals."""

import json
import os

import pytest

from top_bringup.cli import build_parser
from top_core.errors import ConfigError

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")


@pytest.fixture(scope="module")
def two_clip_bag(tmp_path_factory):
    from top_bringup.demo import first_seconds
    from top_motion.bag import load_clips, write_clips

    clips = [first_seconds(c, 1.5) for c in load_clips(os.path.join(ROOT, "bags", "demo_T"))[:2]]
    path = tmp_path_factory.mktemp("labels") / "T_train_small"
    write_clips(str(path), clips, dataset={"purpose": "label-timing test"})
    return str(path), [c.source_id for c in clips]


def _run(argv):
    args = build_parser().parse_args(["label-timing", *argv])
    return args.func(args)


def test_every_clip_gets_the_fastest_rung_that_stood(two_clip_bag, tmp_path, capsys):
    bag, ids = two_clip_bag
    out = tmp_path / "labels.json"
    assert _run(["--dataset", bag, "--ladder", "0.5,100", "--start", "100", "--workers", "2", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["format"] == "top-timing-labels/1" and doc["lower"] == "stiff_stance" and doc["ladder"] == [0.5, 100.0]
    assert list(doc["clips"]) == ids  # every clip, in the bag's order
    for row in doc["clips"].values():
        trials = {float(v): ok for v, ok in row["trials"].items()}
        assert 100.0 in trials  # the start rung is tried first
        stood = [v for v, ok in trials.items() if ok]
        assert row["stood"] == bool(stood)
        assert row["label"] == (max(stood) if stood else 0.5)
        if not trials[100.0]:
            assert 0.5 in trials  # a fall at the top sends the search down
    assert doc["runs"] == sum(len(r["trials"]) for r in doc["clips"].values())
    assert f"[label] wrote {out}" in capsys.readouterr().out


def test_evaluation_bags_and_bad_arguments_are_refused(two_clip_bag, tmp_path):
    bag, _ = two_clip_bag
    out = str(tmp_path / "l.json")
    with pytest.raises(ConfigError, match="an evaluation bag; label training clips only"):
        _run(["--dataset", os.path.join(ROOT, "bags", "eval_T"), "--out", out])
    with pytest.raises(ConfigError, match="--ladder '1,fast'"):
        _run(["--dataset", bag, "--ladder", "1,fast", "--out", out])
    with pytest.raises(ConfigError, match="not a rung"):
        _run(["--dataset", bag, "--ladder", "0.5,1.0", "--start", "2", "--out", out])
    with pytest.raises(ConfigError, match="no such bag"):
        _run(["--dataset", str(tmp_path / "nothing"), "--out", out])
    with pytest.raises(ConfigError, match="--lower 'models/none'"):
        _run(["--dataset", bag, "--lower", "models/none", "--out", out])
    assert not os.path.exists(out)  # nothing written on a refusal


def test_analyse_prints_how_well_the_motion_predicts_the_labels(two_clip_bag, tmp_path, capsys):
    from top_motion.bag import load_clips

    clips = load_clips(os.path.join(ROOT, "bags", "eval_T"))[:6]
    labels = {
        "format": "top-timing-labels/1",
        "lower": "stiff_stance",
        "clips": {c.source_id: {"label": [1.0, 1.5, 100.0][i % 3]} for i, c in enumerate(clips)},
    }
    path = tmp_path / "labels.json"
    path.write_text(json.dumps(labels))
    ladder = ["--ladder", "1.0,1.5,100", "--start", "1.5"]
    assert _run(["--dataset", os.path.join(ROOT, "bags", "eval_T"), *ladder, "--analyse", str(path)]) == 0
    out = capsys.readouterr().out
    assert "[label] 6 clips; label rung mean 1.00" in out and "| constant V = 1.5 | 66.7 % | 1 |" in out
    bag, _ = two_clip_bag  # its clips carry no label
    with pytest.raises(ConfigError, match="0 of the --dataset clips are labelled, need >= 3"):
        _run(["--dataset", bag, *ladder, "--analyse", str(path)])
    with pytest.raises(ConfigError, match="--out: required"):
        _run(["--dataset", bag])

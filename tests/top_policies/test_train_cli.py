"""`top train lower` and `top train top` end to end through their command lines: a dataset bag
on disk, the loader shared by both trainers, one iteration each, the outputs on disk."""

import json
import os

import pytest

from tests.conftest import SynthClip
from top_core.errors import ModelMetadataError
from top_motion.bag import write_clips
from top_motion.clip import Clip


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    path = str(tmp_path_factory.mktemp("cli") / "bag")
    clips = [
        Clip(s.source_id, "synthetic", s.joint_names, s.positions, s.velocities)
        for s in (SynthClip(i, frames=300) for i in range(2))
    ]
    write_clips(path, clips, dataset={"purpose": "trainer CLI test"})
    return path


def test_train_lower_cli_without_latent(dataset, tmp_path):
    from top_policies.lower_body.train import main

    out = str(tmp_path / "lower")
    assert (
        main(["--out", out, "--no-latent", "--iterations", "1", "--num-envs", "2", "--seed", "3", "--dataset", dataset])
        == 0
    )
    meta = json.loads(open(os.path.join(out, "policy.json")).read())
    assert meta["use_latent"] is False and meta["iteration"] == 1
    assert "--dataset" in open(os.path.join(out, "command.txt")).read()


def test_train_top_cli_pairs_with_its_lower_policy(dataset, tiny_lower_policy, tmp_path):
    from top_policies.top_policy.train import main

    out = str(tmp_path / "top")
    assert (
        main(
            [
                "--out",
                out,
                "--no-latent",
                "--lower",
                tiny_lower_policy,
                "--iterations",
                "1",
                "--num-envs",
                "2",
                "--dataset",
                dataset,
            ]
        )
        == 0
    )
    meta = json.loads(open(os.path.join(out, "policy.json")).read())
    assert meta["kind"] == "top_policy" and meta["use_latent"] is False
    # the tiny lower policy has no latent: a full (with-prior) TOP run refuses to pair with it
    with pytest.raises(ModelMetadataError, match="use_latent"):
        main(
            [
                "--out",
                str(tmp_path / "bad"),
                "--lower",
                tiny_lower_policy,
                "--iterations",
                "1",
                "--num-envs",
                "2",
                "--dataset",
                dataset,
            ]
        )


@pytest.fixture(scope="module")
def second_dataset(tmp_path_factory):
    path = str(tmp_path_factory.mktemp("cli2") / "bag")
    clips = [
        Clip(s.source_id, "synthetic", s.joint_names, s.positions, s.velocities)
        for s in (SynthClip(i, frames=300) for i in range(2, 5))
    ]
    write_clips(path, clips, dataset={"purpose": "trainer CLI test, second bag"})
    return path


def test_train_lower_resume_takes_config_overrides_and_several_bags(dataset, second_dataset, tmp_path):
    """The fine-tuning path: resume a run on more data with a few settings changed; the saved
    config stays the base, the overrides are applied key by key, and the run continues."""
    import yaml

    from top_core.errors import ConfigError
    from top_policies.lower_body.train import main

    out = str(tmp_path / "lower")
    assert main(["--out", out, "--no-latent", "--iterations", "1", "--num-envs", "2", "--dataset", dataset]) == 0
    over = tmp_path / "over.yaml"
    over.write_text(
        yaml.safe_dump(
            {
                "dataset": f"{dataset},{second_dataset}",
                "ppo": {"iterations": 2},
                "env": {"randomization": {"push_velocity": 0.3}},
            }
        )
    )
    assert main(["--out", out, "--resume", "--config", str(over)]) == 0
    cfg = yaml.safe_load(open(os.path.join(out, "config.yaml")))
    assert cfg["dataset"] == f"{dataset},{second_dataset}"
    assert cfg["env"]["randomization"]["push_velocity"] == 0.3
    assert cfg["env"]["use_latent"] is False and cfg["env"]["num_envs"] == 2  # kept from the saved run
    meta = json.loads(open(os.path.join(out, "policy.json")).read())
    assert meta["iteration"] == 2
    with open(os.path.join(out, "train_log.csv")) as f:
        assert [r.split(",")[0] for r in f.read().split()[1:]] == ["1", "2"]
    # a bag listed twice, an empty entry, an unknown key: named errors, nothing trained
    for bad, match in (
        ({"dataset": f"{dataset},{dataset}"}, "more than once"),
        ({"dataset": f"{dataset},"}, "no empty entries"),
        ({"env": {"randomization": {"push_speed": 1.0}}}, "push_speed"),
    ):
        over.write_text(yaml.safe_dump({**bad, "ppo": {"iterations": 3}}))
        with pytest.raises(ConfigError, match=match):
            main(["--out", out, "--resume", "--config", str(over)])
    assert json.loads(open(os.path.join(out, "policy.json")).read())["iteration"] == 2

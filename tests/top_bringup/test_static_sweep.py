"""`top static-sweep` end to end on a few keyposes of an evaluation bag: every pose gets a row,
the files are written, and bad arguments are refused naming the argument."""

import argparse
import json
import os

import pytest

from top_bringup.static_sweep import add_arguments, cmd, run
from top_core.errors import ConfigError

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
BAG = os.path.join(ROOT, "bags", "eval_T")


def test_the_stiff_stance_holds_two_keyposes_of_T_and_the_sweep_writes_its_files(tmp_path):
    doc = run(["stiff_stance+fixed:0.01"], [BAG], 2, str(tmp_path), hold=1.0, progress=False)
    res = doc["results"]["stiff_stance+fixed:0.01"]["eval_T"]
    assert res["summary"]["poses"] == 2 and len(res["rows"]) == 2
    assert doc["keyposes_found"]["eval_T"] > 100
    for row in res["rows"]:
        assert row["support_margin_m"] > 0.0 and 0.0 <= row["leg_saturated_share"] <= 1.0
        assert row["held"] == (row["reason"] is None)
    with open(tmp_path / "static_sweep.json", encoding="utf-8") as f:
        assert json.load(f)["results"] == json.loads(json.dumps(doc["results"]))
    assert "| stiff_stance+fixed:0.01 | eval_T | 2 (of " in (tmp_path / "static_sweep.md").read_text()


def test_bad_arguments_are_refused_naming_them(tmp_path):
    ap = argparse.ArgumentParser()
    add_arguments(ap)
    with pytest.raises(ConfigError, match="--dataset .*no such bag"):
        cmd(ap.parse_args(["--controller", "fixed:0.01", "--dataset", str(tmp_path / "nope")]))
    with pytest.raises(ConfigError, match="--max-poses -1"):
        cmd(ap.parse_args(["--controller", "fixed:0.01", "--dataset", BAG, "--max-poses", "-1"]))
    with pytest.raises(ConfigError, match="controller 'bogus'"):
        run(["bogus"], [BAG], 1, str(tmp_path), progress=False)

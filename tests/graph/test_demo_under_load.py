"""`top demo` cannot hang and gives the same result however loaded the machine is: a shortened
demo (the clip's first 2 s, every controller of the full demo) three times in a row through
`top demo-stress`, with two busy-loop processes and a second graph (`top launch sim_hold`, in
real time, in another ROS domain) running the whole time. Every run must complete and print the
same metrics, to the last digit."""

import json
import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.graph
ROOT = os.path.join(os.path.dirname(__file__), "..", "..")


def test_three_shortened_demos_under_load_complete_with_identical_metrics(tmp_path):
    top = os.path.join(os.path.dirname(sys.executable), "top")
    out = tmp_path / "stress"
    r = subprocess.run(
        [top, "demo-stress", "--runs", "3", "--seconds", "2", "--out", str(out), "--work", str(tmp_path / "runs")],
        capture_output=True,
        text=True,
        timeout=1500,
        cwd=ROOT,
    )
    with open(f"{out}.json", encoding="utf-8") as f:
        record = json.load(f)
    failed = [x.get("output_tail", "") for x in record["results"] if x["exit_code"] != 0]
    assert r.returncode == 0, r.stdout[-2000:] + "\n".join(failed)
    assert record["completed"] == 3 and record["identical_metrics"]
    assert all(x["other_graph_running"] for x in record["results"])  # the load lasted the whole series
    metrics = record["results"][0]["metrics"]
    assert len(metrics) >= 2 and all(m["time_cost"] > 0 for m in metrics.values())
    assert os.path.getsize(f"{out}.png") > 0

"""A lockstep teleop session is bit-reproducible: five runs of `top teleop --lockstep` on the
same operator file, with a busy loop competing for the CPU, reach the end of the motion on the
same tick with the same simulator state hash."""

import json
import os
import subprocess
import sys

import pytest

from top_bringup.stress import Load

pytestmark = pytest.mark.graph
ROOT = os.path.join(os.path.dirname(__file__), "..", "..")


def test_five_lockstep_sessions_of_one_file_end_in_the_same_state(tmp_path):
    top = os.path.join(os.path.dirname(sys.executable), "top")
    summaries = []
    with Load(busy=1, other_graph=False):  # a busy loop competes for the CPU the whole time
        for i in range(5):
            bag = tmp_path / f"session_{i}"
            r = subprocess.run(
                [
                    top,
                    "teleop",
                    "--source",
                    f"file:{ROOT}/bags/teleop/fast_wave.npz",
                    "--lockstep",
                    "--controller",
                    "top",
                    "--record",
                    str(bag),
                ],
                capture_output=True,
                text=True,
                timeout=300,
                cwd=ROOT,
            )
            assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
            with open(bag / "session.json", encoding="utf-8") as f:  # every top teleop run writes one
                summaries.append(json.load(f))
    keys = (
        "state_hash_at_end_of_motion",
        "motion_executed_at_sim_time",
        "ticks",
        "dt_mean",
        "lag_max",
        "dt_fastest_2s_mean",
    )

    def figures(s: dict) -> dict:
        window = s["fastest_2s_operator_window"]  # its clip id names the session's start time
        return {**{k: s[k] for k in keys}, "window": (window["from"], window["to"])}

    first = figures(summaries[0])
    assert first["state_hash_at_end_of_motion"] and first["motion_executed_at_sim_time"] is not None
    # the summary's own view of the session: the fast wave found in the reference, and calibration
    start, end = first["window"]
    assert 3.5 <= start <= 4.5 and end == pytest.approx(start + 2.0)
    assert summaries[0]["calibration"]["calibrated"] is True and "upper" in summaries[0]["calibration"]["note"]
    for s in summaries[1:]:
        assert figures(s) == first

"""A lockstep teleop session is bit-reproducible: five runs of `top teleop --lockstep` on the
same operator file, with a busy loop competing for the CPU, reach the end of the motion on the
same tick with the same simulator state hash."""

import json
import multiprocessing
import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.graph
ROOT = os.path.join(os.path.dirname(__file__), "..", "..")


def _burn(stop):
    x = 0
    while not stop.is_set():
        x = (x * 7 + 1) % 1_000_003


def test_five_lockstep_sessions_of_one_file_end_in_the_same_state(tmp_path):
    top = os.path.join(os.path.dirname(sys.executable), "top")
    stop = multiprocessing.Event()
    burner = multiprocessing.Process(target=_burn, args=(stop,), daemon=True)
    burner.start()
    summaries = []
    try:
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
    finally:
        stop.set()
        burner.join(timeout=5)
    keys = ("state_hash_at_end_of_motion", "motion_executed_at_sim_time", "ticks", "dt_mean", "lag_max")
    first = {k: summaries[0][k] for k in keys}
    assert first["state_hash_at_end_of_motion"] and first["motion_executed_at_sim_time"] is not None
    for s in summaries[1:]:
        assert {k: s[k] for k in keys} == first

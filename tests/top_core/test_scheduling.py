"""top_core.scheduling: threads started inside normal_scheduling() run on the normal scheduler,
even in a SCHED_FIFO process, and the caller's policy comes back afterwards."""

import os
import subprocess
import sys

import pytest

CHILD = """
import os, threading
from top_core.scheduling import normal_scheduling
os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(3))
seen = {}
def probe():
    seen["thread"] = os.sched_getscheduler(0)
with normal_scheduling():
    inside = os.sched_getscheduler(0)
    t = threading.Thread(target=probe); t.start(); t.join()
after = os.sched_getscheduler(0)
print(inside == os.SCHED_OTHER, seen["thread"] == os.SCHED_OTHER, after == os.SCHED_FIFO)
"""


def _fifo_permitted() -> bool:
    r = subprocess.run(
        [sys.executable, "-c", "import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))"],
        capture_output=True,
    )
    return r.returncode == 0


def test_threads_started_inside_run_on_the_normal_scheduler_and_the_policy_comes_back():
    if not _fifo_permitted():
        pytest.skip("SCHED_FIFO is not permitted on this machine (no CAP_SYS_NICE or rtprio limit)")
    out = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, check=True, env=os.environ)
    assert out.stdout.split() == ["True", "True", "True"], out.stdout + out.stderr


def test_on_the_normal_scheduler_it_changes_nothing():
    from top_core.scheduling import normal_scheduling

    before = os.sched_getscheduler(0)
    with normal_scheduling():
        assert os.sched_getscheduler(0) == os.SCHED_OTHER
    assert os.sched_getscheduler(0) == before


CHILD_FIFO = """
import os, threading
from top_core.scheduling import fifo_scheduling
seen = {}
def probe():
    seen["thread"] = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)
with fifo_scheduling(7) as ok:
    t = threading.Thread(target=probe); t.start(); t.join()
print(ok, seen["thread"] == (os.SCHED_FIFO, 7), os.sched_getscheduler(0) == os.SCHED_OTHER)
"""


def test_fifo_scheduling_gives_the_block_s_threads_the_priority_and_restores_the_caller():
    out = subprocess.run([sys.executable, "-c", CHILD_FIFO], capture_output=True, text=True, check=True)
    if _fifo_permitted():
        assert out.stdout.split() == ["True", "True", "True"], out.stdout + out.stderr
    else:  # refused: the block runs as the caller did, and says so
        assert out.stdout.split() == ["False", "False", "True"], out.stdout + out.stderr

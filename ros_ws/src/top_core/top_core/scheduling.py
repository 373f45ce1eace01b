"""Thread scheduling helpers (pure, Linux): a node process may run under SCHED_FIFO (its graph
file's ``rt_priority``), and every thread it creates inherits that policy."""

from __future__ import annotations

import contextlib
import os


@contextlib.contextmanager
def _policy(policy: int, priority: int):
    """Run the block, and the threads it creates, under ``policy`` at ``priority``; yields whether
    the calling thread runs so (False: not permitted, the block runs as the caller did). The
    caller's policy is restored after."""
    if not hasattr(os, "sched_getscheduler"):
        yield False
        return
    before, param = os.sched_getscheduler(0), os.sched_getparam(0)
    if (before, param.sched_priority) == (policy, priority):
        yield True
        return
    try:
        os.sched_setscheduler(0, policy, os.sched_param(priority))
    except PermissionError:
        yield False
        return
    try:
        yield True
    finally:
        try:
            os.sched_setscheduler(0, before, param)
        except PermissionError:  # a process may always lower itself; raising back needs the right
            pass


def normal_scheduling():
    """Run the block, and the threads it creates, on the normal scheduler (SCHED_OTHER).

    A real-time control process must not hand its priority to helper threads that do unbounded
    work (a viewer's render thread, a software renderer's workers): they would take the cores
    the control loop's other processes wait for. The calling thread's policy is restored after.
    """
    return _policy(os.SCHED_OTHER, 0)


def fifo_scheduling(priority: int):
    """Run the block, and the threads it creates, under SCHED_FIFO at ``priority``; yields whether
    that was permitted (False: the block runs as the caller did). The caller's policy is restored
    after. For an observer that must see a real-time graph's messages when they arrive."""
    return _policy(os.SCHED_FIFO, priority)

"""Thread scheduling helpers (pure, Linux): a node process may run under SCHED_FIFO (its graph
file's ``rt_priority``), and every thread it creates inherits that policy."""

from __future__ import annotations

import contextlib
import os


@contextlib.contextmanager
def normal_scheduling():
    """Run the block, and the threads it creates, on the normal scheduler (SCHED_OTHER).

    A real-time control process must not hand its priority to helper threads that do unbounded
    work (a viewer's render thread, a software renderer's workers): they would take the cores
    the control loop's other processes wait for. The calling thread's policy is restored after.
    """
    if not hasattr(os, "sched_getscheduler"):
        yield
        return
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    lowered = policy != os.SCHED_OTHER
    if lowered:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    try:
        yield
    finally:
        if lowered:
            try:
                os.sched_setscheduler(0, policy, param)
            except PermissionError:  # a process may always lower itself; raising back needs the right
                pass


@contextlib.contextmanager
def fifo_scheduling(priority: int):
    """Run the block, and the threads it creates, under SCHED_FIFO at ``priority``; yields whether
    that was permitted (False: the block runs as the caller did). The caller's policy is restored
    after. For an observer that must see a real-time graph's messages when they arrive."""
    if not hasattr(os, "sched_getscheduler"):
        yield False
        return
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError:
        yield False
        return
    try:
        yield True
    finally:
        os.sched_setscheduler(0, policy, param)

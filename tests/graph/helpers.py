"""Helpers for multi-process graph tests: start a graph, observe it, stop it."""

from __future__ import annotations

import contextlib
import os
import sys

from top_bringup.graph import GraphSpec, NodeSpec
from top_bringup.launcher import Launcher
from top_ros import probe

HERE = os.path.dirname(os.path.abspath(__file__))
FAKE_NODE = os.path.join(HERE, "fake_node.py")


def graph(*nodes: dict, name="test", ready_timeout=60.0, grace_period=3.0) -> GraphSpec:
    return GraphSpec(
        name=name, nodes=tuple(NodeSpec(**n) for n in nodes), ready_timeout=ready_timeout, grace_period=grace_period
    )


@contextlib.contextmanager
def running(spec: GraphSpec):
    lines: list[str] = []
    launcher = Launcher(spec, log=lines.append)
    launcher.start()
    try:
        launcher.wait_ready()
        yield launcher
    finally:
        launcher.stop()


class Probe(probe.Probe):
    """The stack's probe node (background spin); ``wait`` fails the test on timeout."""

    def __init__(self, name="probe"):
        super().__init__(name)

    def wait(self, predicate, timeout=30.0, what="condition"):
        if not self.wait_until(predicate, timeout):
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")


PYTHON = sys.executable

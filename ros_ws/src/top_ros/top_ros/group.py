"""Several TOP nodes in one process, on one executor (a graph's ``process:`` key):

    python -m top_ros.group --node time_optimizer=time_optimizer --node lower_body_policy=legs \\
        --ros-args --params-file PARAMS.yaml

Each ``--node EXECUTABLE=NAME`` names a node executable (its console-script entry point) and the
graph's name for it; the node class is the TopNode subclass that the executable's module
defines. They stay separate rclpy nodes, exchanging topics as before; what they share is the
process, the executor and its thread. The parameters file holds one section per node name.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable
from importlib.metadata import entry_points

from rclpy.node import Node

from top_core.errors import ConfigError


def node_class(executable: str):
    """The TopNode subclass behind console script ``executable``."""
    from top_ros.node import TopNode

    eps = [ep for ep in entry_points(group="console_scripts") if ep.name == executable]
    if not eps:
        raise ConfigError(f"node executable {executable!r} is not an installed console script (run `make setup`)")
    module = importlib.import_module(eps[0].value.split(":")[0])
    classes = [
        v
        for v in vars(module).values()
        if isinstance(v, type) and issubclass(v, TopNode) and v is not TopNode and v.__module__ == module.__name__
    ]
    if len(classes) != 1:
        raise ConfigError(
            f"node executable {executable!r}: module {module.__name__} defines {len(classes)} TopNode classes "
            f"({[c.__name__ for c in classes]}); a process group needs exactly one"
        )
    return classes[0]


def parse_nodes(argv: list[str]) -> tuple[list[tuple[str, str]], list[str]]:
    """(executable, name) pairs from the ``--node`` options, and the rest (the ROS arguments)."""
    nodes, rest, i = [], [], 0
    while i < len(argv):
        if argv[i] == "--node" and i + 1 < len(argv):
            exe, sep, name = argv[i + 1].partition("=")
            if not sep or not exe or not name:
                raise ConfigError(f"--node {argv[i + 1]!r}: expected EXECUTABLE=NAME")
            nodes.append((exe, name))
            i += 2
        elif argv[i] == "--ros-args":
            rest = argv[i:]
            break
        else:
            raise ConfigError(f"unexpected argument {argv[i]!r}; expected --node EXECUTABLE=NAME ... --ros-args ...")
    if not nodes:
        raise ConfigError("no --node EXECUTABLE=NAME given")
    return nodes, rest


def _factory(cls, name: str) -> Callable[[], Node]:
    def build() -> Node:
        return cls(node_name=name)

    build.__name__ = name  # named in run_group's start-up errors
    build.stop_drain = getattr(cls, "stop_drain", 0.0)  # type: ignore[attr-defined]  # a recorder drains on stop
    return build


def main(argv=None) -> int:
    from top_ros.node import run_group

    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        nodes, ros_args = parse_nodes(argv)
        factories = [_factory(node_class(exe), name) for exe, name in nodes]
    except ConfigError as e:
        print(f"[top_ros.group] error: {e}", file=sys.stderr, flush=True)
        return 2
    return run_group(factories, [sys.argv[0], *ros_args])


if __name__ == "__main__":
    sys.exit(main())

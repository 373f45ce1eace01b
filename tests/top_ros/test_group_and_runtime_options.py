"""Process groups (top_ros.group, GraphSpec.processes) and the runtime levers of a node process
(top_ros.runtime_options): what they accept and how they refuse."""

import pytest

from top_bringup.graph import GraphSpec, NodeSpec
from top_core.errors import ConfigError, UnknownNameError
from top_ros.group import node_class, parse_nodes
from top_ros.runtime_options import RuntimeOptions


def test_runtime_options_from_the_environment_and_their_refusals():
    assert RuntimeOptions.from_env({}) == RuntimeOptions("events", "auto", True)
    assert RuntimeOptions.from_env({"TOP_EXECUTOR": "single"}).executor == "single"
    o = RuntimeOptions.from_env({"TOP_EXECUTOR": "events", "TOP_GC": "freeze", "TOP_ROS_SERVICES": "off"})
    assert (o.executor, o.gc, o.ros_services) == ("events", "freeze", False)
    assert o.node_kwargs() == {"start_parameter_services": False, "enable_rosout": False}
    assert RuntimeOptions().node_kwargs() == {}
    for key, bad in (("TOP_EXECUTOR", "multi"), ("TOP_GC", "off"), ("TOP_ROS_SERVICES", "no")):
        with pytest.raises(UnknownNameError, match=f"{key} '{bad}' does not exist. Available"):
            RuntimeOptions.from_env({key: bad})


def test_group_arguments_and_node_classes():
    nodes, rest = parse_nodes(["--node", "time_optimizer=to", "--node", "lower_body_policy=legs", "--ros-args", "-x"])
    assert nodes == [("time_optimizer", "to"), ("lower_body_policy", "legs")] and rest == ["--ros-args", "-x"]
    assert node_class("time_optimizer").__name__ == "TimeOptimizer"
    assert node_class("sim_bridge").__name__ == "SimBridge"
    with pytest.raises(ConfigError, match="EXECUTABLE=NAME"):
        parse_nodes(["--node", "time_optimizer"])
    with pytest.raises(ConfigError, match="no --node"):
        parse_nodes(["--ros-args"])
    with pytest.raises(ConfigError, match="'no_such_node' is not an installed console script"):
        node_class("no_such_node")


def test_graph_processes_and_what_a_group_refuses():
    a, b, c = NodeSpec("a", "sim_bridge"), NodeSpec("b", "time_optimizer", process="p"), NodeSpec("c", "x", process="p")
    g = GraphSpec("g", (a, b, c))
    assert {k: [n.name for n in v] for k, v in g.processes().items()} == {"a": ["a"], "p": ["b", "c"]}
    with pytest.raises(ConfigError, match="cannot own the terminal or be restarted"):
        NodeSpec("d", "x", process="p", restart=True)
    with pytest.raises(ConfigError, match="process names \\['a'\\] are also node names"):
        GraphSpec("g", (a, NodeSpec("b", "x", process="a")))
    with pytest.raises(ConfigError, match="different nice"):
        GraphSpec("g", (b, NodeSpec("c", "x", process="p", nice=-5)))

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
    with pytest.raises(ConfigError, match="different rt_priority"):
        GraphSpec("g", (b, NodeSpec("c", "x", process="p", rt_priority=20)))


def test_scheduling_options_from_a_graph_file_to_the_node_environment(monkeypatch):
    from top_bringup.graph import load_graph
    from top_bringup.launcher import node_environment

    with pytest.raises(ConfigError, match="rt_priority=99 is outside \\[0, 98\\]"):
        NodeSpec("a", "x", rt_priority=99)
    with pytest.raises(ConfigError, match="cpus \\[0, -1\\] holds \\[-1\\]"):
        NodeSpec("a", "x", cpus=(0, -1))
    spec = NodeSpec("a", "x", rt_priority=30, cpus=(1,))
    env = node_environment(spec)
    assert env["TOP_RT_PRIORITY"] == "30" and env["TOP_CPUS"] == "1"
    assert RuntimeOptions.from_env(env).rt_priority == 30 and RuntimeOptions.from_env(env).cpus == (1,)
    monkeypatch.delenv("TOP_RT_PRIORITY", raising=False)
    assert "TOP_RT_PRIORITY" not in node_environment(NodeSpec("a", "x"))
    sim = {n.name: n for n in load_graph("teleop").nodes}["sim_bridge"]
    assert isinstance(sim.cpus, tuple) and 0 <= sim.rt_priority <= 98
    for key, bad, match in (
        ("TOP_RT_PRIORITY", "high", "expected an integer in \\[0, 98\\]"),
        ("TOP_RT_PRIORITY", "120", "expected an integer in \\[0, 98\\]"),
        ("TOP_CPUS", "0;1", "expected comma-separated core numbers"),
    ):
        with pytest.raises(ConfigError, match=f"{key}={bad!r}: {match}"):
            RuntimeOptions.from_env({key: bad})


def test_apply_scheduling_sets_fifo_and_affinity_in_the_process_and_warns_where_not_permitted(monkeypatch):
    import os
    import subprocess
    import sys

    from top_ros.runtime_options import apply_scheduling

    # in a child process: a FIFO pytest would outrank everything else on the machine
    code = (
        "import os; from top_ros.runtime_options import RuntimeOptions, apply_scheduling; "
        "w = apply_scheduling(RuntimeOptions.from_env()); "
        "print(os.sched_getscheduler(0) == os.SCHED_FIFO, os.sched_getparam(0).sched_priority, "
        "sorted(os.sched_getaffinity(0)), w)"
    )
    core = min(os.sched_getaffinity(0))
    env = {**os.environ, "TOP_RT_PRIORITY": "5", "TOP_CPUS": f"{core},999"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
    fifo, prio, cpus, warnings = out.split(" ", 3)
    assert cpus == f"[{core}]" and "only [" in warnings and "999" in warnings
    if fifo == "True":  # permitted on this machine
        assert prio == "5" and "SCHED_FIFO" not in warnings
    else:
        assert "SCHED_FIFO priority 5 is not permitted here" in warnings

    def refuse(*_):
        raise PermissionError

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    (w,) = apply_scheduling(RuntimeOptions(rt_priority=10))
    assert "SCHED_FIFO priority 10 is not permitted here" in w and "ulimit -r" in w
    assert apply_scheduling(RuntimeOptions(cpus=(999,))) == [
        f"cpus [999]: none is available (this process may use {sorted(os.sched_getaffinity(0))}); ignored"
    ]


def test_a_graph_runtime_sets_its_nodes_options_unless_the_environment_does(monkeypatch):
    from top_bringup.graph import load_graph
    from top_bringup.launcher import node_environment

    for var in ("TOP_GC", "TOP_ROS_SERVICES", "TOP_EXECUTOR"):
        monkeypatch.delenv(var, raising=False)
    g = GraphSpec("g", (NodeSpec("a", "x"),), runtime={"gc": "freeze", "ros_services": False})
    env = node_environment(g.nodes[0], g.runtime)
    assert RuntimeOptions.from_env(env) == RuntimeOptions("events", "freeze", False)
    monkeypatch.setenv("TOP_GC", "auto")  # a lever compared by hand on the same graph file
    assert node_environment(g.nodes[0], g.runtime)["TOP_GC"] == "auto"
    with pytest.raises(ConfigError, match="unknown runtime key\\(s\\) \\['threads'\\]. Valid keys"):
        GraphSpec("g", (NodeSpec("a", "x"),), runtime={"threads": 2})
    with pytest.raises(UnknownNameError, match="TOP_GC 'never' does not exist"):
        GraphSpec("g", (NodeSpec("a", "x"),), runtime={"gc": "never"})
    teleop = load_graph("teleop", controller="fixed:0.01")  # the rebuilt spec keeps its runtime
    assert teleop.runtime == {"gc": "freeze", "ros_services": False} and teleop.controller == "fixed:0.01"

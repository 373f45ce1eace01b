"""The opt-in viz node: `top launch --viz` and `top teleop --viz` add it, nothing else does."""

import pytest

from top_bringup.cli import _maybe_viz, build_parser
from top_bringup.docs import check_parameters, node_schemas
from top_bringup.graph import VIZ_NODE, builtin_graphs, load_graph, with_viz
from top_core.errors import ConfigError


def test_no_graph_starts_viz_unless_asked():
    for name in builtin_graphs():
        assert VIZ_NODE not in {n.name for n in load_graph(name).nodes}, name
    args = build_parser().parse_args(["launch", "sim_hold"])
    assert not args.viz and _maybe_viz(load_graph("sim_hold"), args) == load_graph("sim_hold")


@pytest.mark.parametrize(
    "argv",
    [
        ["launch", "sim_hold", "--viz", "--viz-port", "9001"],
        ["teleop", "--source", "udp", "--viz", "--viz-port", "9001"],
    ],
)
def test_the_viz_flag_adds_an_optional_viz_node(argv):
    args = build_parser().parse_args(argv)
    graph = _maybe_viz(load_graph("sim_hold"), args)
    (viz,) = [n for n in graph.nodes if n.name == VIZ_NODE]
    assert (viz.executable, viz.required, viz.parameters) == ("viz", False, {"port": 9001})
    check_parameters(viz.executable, viz.name, viz.parameters)  # the node declares what the switch sets


def test_with_viz_refuses_a_second_viz_node_and_a_bad_port():
    graph = with_viz(load_graph("sim_hold"), 0)
    with pytest.raises(ConfigError, match="already has a node named 'viz'"):
        with_viz(graph, 8765)
    with pytest.raises(ConfigError, match=r"port 70000 is outside \[0, 65535\]"):
        with_viz(load_graph("sim_hold"), 70000)


def test_viz_is_an_installed_node_with_a_parameter_schema():
    assert "viz" in node_schemas()
    with pytest.raises(ConfigError, match="unknown parameter.*'host'"):
        check_parameters("viz", "viz", {"host": "0.0.0.0"})

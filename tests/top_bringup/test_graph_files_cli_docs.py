"""Graph files, the CLI's argument handling and the generated parameter docs (no processes)."""

import os

import pytest

from top_bringup.cli import _parse_overrides, build_parser, main
from top_bringup.docs import parameters_markdown
from top_bringup.graph import GraphSpec, NodeSpec, builtin_graphs, load_graph
from top_core.errors import ConfigError

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_builtin_graphs_load_and_name_real_executables():
    assert {"sim_hold", "pipeline", "teleop"} <= set(builtin_graphs())
    venv_bin = os.path.join(ROOT, ".venv", "bin")
    for name in builtin_graphs():
        g = load_graph(name)
        for n in g.nodes:
            assert os.path.exists(os.path.join(venv_bin, n.executable)), f"{name}: {n.executable} is not installed"


def test_overrides_are_validated():
    assert _parse_overrides(["time_optimizer.fixed_dt=0.03", "sim_bridge.mode=realtime"]) == {
        "time_optimizer": {"fixed_dt": 0.03},
        "sim_bridge": {"mode": "realtime"},
    }
    with pytest.raises(ConfigError, match="node.param=value"):
        _parse_overrides(["fixed_dt=0.03"])
    g = load_graph("pipeline", {"time_optimizer": {"fixed_dt": 0.05}})
    assert next(n for n in g.nodes if n.name == "time_optimizer").parameters["fixed_dt"] == 0.05


def test_graph_spec_rejects_bad_graphs():
    with pytest.raises(ConfigError, match="no nodes"):
        GraphSpec(name="empty", nodes=())
    with pytest.raises(ConfigError, match="own the terminal"):
        GraphSpec(name="t", nodes=(NodeSpec("a", "x", terminal=True), NodeSpec("b", "y", terminal=True)))


def test_cli_errors_are_clear(capsys):
    assert main(["launch", "no_such_graph"]) == 2
    assert "built-in" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        build_parser().parse_args(["eval", "--set", "X", "--controller", "top"])
    assert main(["teleop", "--source", "udp", "--lockstep"]) == 2  # refused before any node starts
    assert "--lockstep needs a file source" in capsys.readouterr().err
    assert main(["teleop-session", "--pacing", "sometimes", "--out", "/nonexistent/never"]) == 2
    assert "lockstep" in capsys.readouterr().err


def test_parameter_docs_are_generated_from_the_schemas():
    with open(os.path.join(ROOT, "docs", "parameters.md"), encoding="utf-8") as f:
        committed = f.read()
    assert committed == parameters_markdown(), "docs/parameters.md is stale: run `top docs`"
    for node in ("sim_bridge", "time_optimizer", "lower_body_policy", "motion_encoder", "bag_player", "teleop"):
        assert f"## {node}" in committed


def test_graphs_run_the_default_controller_and_a_named_one():
    from top_bringup.controllers import DEFAULT_CONTROLLER, node_parameters, parse
    from top_bringup.graph import load_graph

    want = node_parameters(parse(DEFAULT_CONTROLLER))
    for name in ("pipeline", "teleop"):
        g = {n.name: n.parameters for n in load_graph(name).nodes}
        for node, params in want.items():
            assert {k: g[node][k] for k in params} == params, (name, node)
    g = {n.name: n.parameters for n in load_graph("pipeline", controller="stiff_stance+speed_limit:1.2").nodes}
    assert g["time_optimizer"]["mode"] == "speed_limit" and g["time_optimizer"]["speed_limit"] == 1.2
    assert g["lower_body_policy"]["controller"] == "stiff_stance"
    g = {
        n.name: n.parameters
        for n in load_graph("pipeline", {"time_optimizer": {"fixed_dt": 0.03}}, controller="fixed:0.05").nodes
    }
    assert g["time_optimizer"]["fixed_dt"] == 0.03  # the command line's overrides win


def test_a_misspelt_node_parameter_is_refused_before_anything_starts():
    from top_bringup.docs import node_schemas
    from top_bringup.graph import load_graph
    from top_bringup.launcher import Launcher
    from top_core.errors import ConfigError

    schemas = node_schemas()
    assert {"sim_bridge", "time_optimizer", "lower_body_policy", "teleop", "bag_player"} <= set(schemas)
    graph = load_graph("pipeline", {"lower_body_policy": {"controler": "hold"}})  # codespell:ignore controler
    launcher = Launcher(graph, log=lambda _: None)
    with pytest.raises(
        ConfigError, match=r"lower_body_policy.*unknown parameter\(s\) \['controler'\].*valid: .*controller"
    ):  # codespell:ignore controler
        launcher.start()
    assert launcher.procs == {}  # nothing was started
    for name in ("pipeline", "teleop", "sim_hold"):  # the built-in graphs are clean
        Launcher(load_graph(name), log=lambda _: None).check()


def test_top_graphs_says_what_each_graph_is_for():
    from top_bringup.graph import builtin_graphs, graph_summary

    for name in builtin_graphs():
        assert graph_summary(name) != "(no description)", name
    assert "simulator alone" in graph_summary("sim_hold")


def test_every_relative_link_of_the_readme_and_docs_resolves():
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    broken = []
    for doc in [root / "README.md", *sorted((root / "docs").glob("*.md"))]:
        for target in re.findall(r"\]\(([^)\s]+)\)", doc.read_text(encoding="utf-8")):
            if re.match(r"^(https?:|mailto:|#)", target):
                continue
            if not (doc.parent / target.split("#")[0]).exists():
                broken.append(f"{doc.relative_to(root)}: {target}")
    assert not broken, "links to nothing:\n" + "\n".join(broken)

"""Launcher start/stop/failure paths, with real processes over DDS."""

import os
import signal
import subprocess
import sys
import time

import psutil
import pytest

from tests.graph.helpers import FAKE_NODE, graph, running
from top_bringup.launcher import GraphError, Launcher

pytestmark = pytest.mark.graph


def fake(name, behaviour="ready", **kw):
    return {"name": name, "executable": FAKE_NODE, "use_sim_time": False, "parameters": {"behaviour": behaviour}, **kw}


def test_waits_for_ready_and_stops_everything():
    spec = graph(fake("a"), fake("b"))
    with running(spec) as launcher:
        pids = [p.popen.pid for p in launcher.procs.values()]
        assert all(psutil.pid_exists(p) for p in pids)
    for p in launcher.procs.values():
        assert p.popen.poll() is not None


def test_nice_sets_the_node_process_priority_and_is_range_checked():
    from top_core.errors import ConfigError

    with running(graph(fake("plain"), fake("polite", nice=7))) as launcher:
        assert os.getpriority(os.PRIO_PROCESS, launcher.procs["polite"].popen.pid) == 7  # absolute, as nice(1) -n
        assert os.getpriority(os.PRIO_PROCESS, launcher.procs["plain"].popen.pid) == os.getpriority(os.PRIO_PROCESS, 0)
    with pytest.raises(ConfigError, match="nice=-30"):
        graph(fake("greedy", nice=-30))


def test_node_that_dies_before_ready_is_named():
    launcher = Launcher(graph(fake("good"), fake("bad", "crash_at_start")), log=lambda _: None)
    launcher.start()
    with pytest.raises(GraphError, match="'bad' exited with code 3"):
        launcher.wait_ready()
    launcher.stop()


def test_node_that_never_becomes_ready_is_named():
    launcher = Launcher(graph(fake("slow", "never_ready"), ready_timeout=4.0), log=lambda _: None)
    launcher.start()
    with pytest.raises(GraphError, match=r"\['slow'\] did not become ready within 4.0 s"):
        launcher.wait_ready()
    launcher.stop()


def test_required_node_death_exits_non_zero_naming_it():
    lines = []
    code = Launcher(graph(fake("keeper"), fake("victim", "die_after_ready")), log=lines.append).run()
    assert code == 1
    assert any("required node 'victim' died (exit code 4)" in line for line in lines)


def test_restart_parameter_restarts_a_dead_node():
    lines = []
    code = Launcher(graph(fake("victim", "die_after_ready", restart=True, max_restarts=2)), log=lines.append).run()
    assert code == 1
    assert sum("restarting" in line for line in lines) == 2


def test_escalates_to_sigkill_for_a_node_that_ignores_sigint_and_sigterm():
    spec = graph(fake("stubborn", "ignore_sigint"), grace_period=1.0)
    t0 = time.monotonic()
    with running(spec) as launcher:
        proc = launcher.procs["stubborn"].popen
    assert proc.poll() is not None
    assert time.monotonic() - t0 < 30


def test_cli_ctrl_c_stops_the_graph_with_exit_0(tmp_path):
    gfile = tmp_path / "g.yaml"
    gfile.write_text(f"name: cli\nnodes:\n  - name: n1\n    executable: {FAKE_NODE}\n    use_sim_time: false\n")
    top = os.path.join(os.path.dirname(sys.executable), "top")
    p = subprocess.Popen([top, "launch", str(gfile)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    for line in p.stdout:
        lines.append(line)
        if "ready" in line and "all" in line:
            break
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=30)
    assert p.returncode == 0, "".join(lines) + out
    assert "stopping the graph" in out


def _cli_graph(tmp_path):
    gfile = tmp_path / "g.yaml"
    gfile.write_text(f"name: cli\nnodes:\n  - name: n1\n    executable: {FAKE_NODE}\n    use_sim_time: false\n")
    return [os.path.join(os.path.dirname(sys.executable), "top"), "launch", str(gfile)]


def _node_pids(launcher_pid: int) -> list[int]:
    return [c.pid for c in psutil.Process(launcher_pid).children()]


def _wait_ready(p) -> list[str]:
    lines = []
    for line in p.stdout:
        lines.append(line)
        if "ready" in line and "all" in line:
            return lines
    raise AssertionError("".join(lines))


def test_ctrl_c_stops_the_graph_even_when_the_launcher_started_with_sigint_ignored(tmp_path):
    # what a non-interactive shell does to a job it starts in the background (cmd &)
    p = subprocess.Popen(
        _cli_graph(tmp_path),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN),
    )
    lines = _wait_ready(p)
    nodes = _node_pids(p.pid)
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=30)
    assert p.returncode == 0 and "stopping the graph" in out, "".join(lines) + out
    assert nodes and not any(psutil.pid_exists(n) and psutil.Process(n).status() != "zombie" for n in nodes)


def test_the_nodes_end_when_their_launcher_is_killed_outright(tmp_path):
    p = subprocess.Popen(_cli_graph(tmp_path), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    _wait_ready(p)
    nodes = _node_pids(p.pid)
    assert nodes
    p.kill()  # SIGKILL: the launcher cannot stop them
    p.wait(timeout=10)
    deadline = time.monotonic() + 20
    alive = nodes
    while alive and time.monotonic() < deadline:
        alive = [n for n in nodes if psutil.pid_exists(n) and psutil.Process(n).status() != "zombie"]
        time.sleep(0.1)
    assert not alive, f"node process(es) {alive} outlived their launcher"


def test_an_optional_node_that_is_not_ready_does_not_hold_the_graph_back(monkeypatch):
    import top_bringup.launcher as launcher_module

    monkeypatch.setattr(launcher_module, "OPTIONAL_GRACE", 1.0)
    lines = []
    launcher = Launcher(
        graph(fake("core"), fake("extra", "never_ready", required=False), ready_timeout=30.0), log=lines.append
    )
    launcher.start()
    try:
        t0 = time.monotonic()
        launcher.wait_ready()  # returns once the required node is ready and the grace has passed
        assert time.monotonic() - t0 < 30.0
        assert any("optional node(s) ['extra'] not ready" in line for line in lines)
    finally:
        launcher.stop()
    # a required node that never gets ready still fails the start
    strict = Launcher(graph(fake("core"), fake("extra", "never_ready"), ready_timeout=4.0), log=lambda _: None)
    strict.start()
    with pytest.raises(GraphError, match=r"\['extra'\] did not become ready"):
        strict.wait_ready()
    strict.stop()

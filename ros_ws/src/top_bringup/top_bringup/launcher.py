"""`top launch`: start each node of a graph as its own process, wait until every node says
it is ready, prefix their logs, and stop them all cleanly (SIGINT, then SIGTERM, then SIGKILL).

Exit codes: 0 when the graph ended cleanly (Ctrl-C, or an ``ends_graph`` node finished),
1 when a required node died or never became ready (the message names it).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field

import yaml

from top_bringup.graph import GraphSpec, NodeSpec
from top_ros.lifetime import LAUNCHER_PID


def repo_root() -> str:
    """TOP_ROOT, or the checkout this package is installed from (editable install)."""
    return os.environ.get("TOP_ROOT") or os.path.abspath(os.path.join(os.path.dirname(__file__), *[".."] * 4))


def node_environment(spec: NodeSpec | None = None, runtime: dict | None = None) -> dict[str, str]:
    """The environment of a node process: ``spec``'s scheduling and the graph's ``runtime``
    options (top_ros.runtime_options; a variable already set in the environment wins)."""
    from top_bringup.graph import runtime_environment

    env = dict(os.environ)
    for key, value in runtime_environment(runtime or {}).items():
        env.setdefault(key, value)
    root = repo_root()
    env.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", os.path.join(root, "dds", "fastdds_localhost.xml"))
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    env.setdefault("TOP_ROOT", root)
    env.setdefault("MUJOCO_GL", "egl")  # headless offscreen rendering (sim_bridge video_path)
    env["PYTHONUNBUFFERED"] = "1"
    env[LAUNCHER_PID] = str(os.getpid())  # its nodes end with it (top_ros.lifetime)
    if spec is not None:
        if spec.rt_priority:
            env["TOP_RT_PRIORITY"] = str(spec.rt_priority)
        if spec.cpus:
            env["TOP_CPUS"] = ",".join(str(c) for c in spec.cpus)
    return env


def executable_path(name: str) -> str:
    if os.path.isabs(name):
        if not os.access(name, os.X_OK):
            raise FileNotFoundError(f"node executable {name} does not exist or is not executable")
        return name
    here = os.path.dirname(sys.executable)
    path = os.path.join(here, name)
    if os.path.isfile(path):
        return path
    found = shutil.which(name)
    if not found:
        raise FileNotFoundError(f"node executable {name!r} is not installed in {here} (run `make setup`)")
    return found


def _expand(value, env: dict):
    if isinstance(value, str):
        import string

        return string.Template(value).safe_substitute(env)
    if isinstance(value, list):
        return [_expand(v, env) for v in value]
    return value


@dataclass
class Proc:
    spec: NodeSpec
    popen: subprocess.Popen
    restarts: int = 0
    threads: list = field(default_factory=list)


class GraphError(RuntimeError):
    pass


OPTIONAL_GRACE = 15.0  # s an optional (required: false) node may take to get ready once the rest is


class Launcher:
    def __init__(self, graph: GraphSpec, log=None, quiet_nodes: bool = False):
        self.graph = graph
        self.procs: dict[str, Proc] = {}
        self._tmp = tempfile.mkdtemp(prefix=f"top_{graph.name}_")
        self._log = log or (lambda line: print(line, flush=True))
        self._quiet = quiet_nodes
        self._stopping = False
        self.lines: dict[str, list[str]] = {}

    # ----------------------------------------------------------- processes
    def _params_file(self, label: str, specs: tuple[NodeSpec, ...]) -> str:
        # ${TOP_ROOT} (and other ${VARS}) in string parameters: graph files name repo paths portably
        env = node_environment()
        sections = {}
        for spec in specs:
            params = {k: _expand(v, env) for k, v in spec.parameters.items()}
            params["use_sim_time"] = spec.use_sim_time
            sections[spec.name] = {"ros__parameters": params}
        path = os.path.join(self._tmp, f"{label}.yaml")
        with open(path, "w", encoding="utf-8") as f:
            yaml.safe_dump(sections, f)
        return path

    def _start(self, spec: NodeSpec) -> Proc:
        return self._start_process(spec.name, (spec,))[0]

    def _start_process(self, label: str, specs: tuple[NodeSpec, ...]) -> list[Proc]:
        """One OS process for ``specs``: a node's own executable, or a process group (top_ros.group)."""
        spec = specs[0]
        if spec.process:
            for s in specs:
                executable_path(s.executable)  # a missing executable is named before anything starts
            nodes = [a for s in specs for a in ("--node", f"{s.executable}={s.name}")]
            cmd = [sys.executable, "-m", "top_ros.group", *nodes, "--ros-args"]
        else:
            exe = executable_path(spec.executable)
            # A .py file runs on this interpreter (the venv's), whatever its shebang says.
            prefix = [sys.executable, exe] if exe.endswith(".py") else [exe]
            cmd = [*prefix, "--ros-args", "-r", f"__node:={spec.name}"]
        cmd += ["--params-file", self._params_file(label, specs)]
        if spec.terminal:
            # Inherits the terminal (and its process group, to keep the controlling tty).
            popen = subprocess.Popen(cmd, env=node_environment(spec, self.graph.runtime))
            proc = Proc(spec, popen)
        else:
            popen = subprocess.Popen(
                cmd,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                env=node_environment(spec, self.graph.runtime),
                text=True,
                bufsize=1,
                start_new_session=True,
            )
            proc = Proc(spec, popen)
            t = threading.Thread(target=self._pump, args=(label, [s.name for s in specs], popen), daemon=True)
            t.start()
            proc.threads.append(t)
        if spec.nice:
            self._set_priority(label, popen.pid, spec.nice)
        # every node of a group is supervised through the one process they share
        procs = [proc] + [Proc(s, popen) for s in specs[1:]]
        for p in procs:
            self.procs[p.spec.name] = p
        return procs

    def _set_priority(self, name: str, pid: int, nice: int) -> None:
        try:
            os.setpriority(os.PRIO_PROCESS, pid, nice)
        except PermissionError:
            self._log(
                f"[launch] could not set {name}'s priority to nice {nice} (needs CAP_SYS_NICE): it runs at the "
                "default priority, and a realtime graph may miss more deadlines"
            )
        except ProcessLookupError:
            pass  # it exited already; the monitor reports that

    def _pump(self, label: str, names: list[str], popen: subprocess.Popen) -> None:
        bufs = [self.lines.setdefault(name, []) for name in names]
        for line in popen.stdout:
            line = line.rstrip("\n")
            for buf in bufs:
                buf.append(line)
                if len(buf) > 2000:
                    del buf[:1000]
            if not self._quiet:
                self._log(f"[{label}] {line}")

    def check(self) -> None:
        """Refuse a graph whose nodes are given parameters they do not declare, before anything starts."""
        from top_bringup.docs import check_parameters

        for spec in self.graph.nodes:
            check_parameters(spec.executable, spec.name, spec.parameters)

    def start(self) -> None:
        self.check()
        groups = self.graph.processes()
        for label, specs in groups.items():
            self._start_process(label, specs)
        self._log(
            f"[launch] started {len(self.procs)} node(s) of graph {self.graph.name!r} in {len(groups)} process(es): "
            + ", ".join(
                label if len(specs) == 1 else f"{label} ({', '.join(s.name for s in specs)})"
                for label, specs in groups.items()
            )
        )

    # ----------------------------------------------------------- readiness
    def wait_ready(self) -> None:
        """Block until every node published NodeStatus.ready, or raise GraphError naming the node."""
        from top_msgs.msg import NodeStatus
        from top_ros import qos
        from top_ros.probe import Probe

        probe = Probe("top_launcher", background=False)
        ready: set[str] = set()
        try:
            for name in self.procs:
                probe.node.create_subscription(
                    NodeStatus,
                    f"/{name}/status",
                    lambda m, n=name: ready.add(n) if m.ready else None,
                    qos.STATUS,
                )
            deadline = time.monotonic() + self.graph.ready_timeout
            required = {n for n, p in self.procs.items() if p.spec.required}
            optional_deadline = None
            while len(ready) < len(self.procs):
                probe.spin_once(timeout_sec=0.05)
                if required <= ready:
                    # optional nodes (a recorder) get a grace period but never hold the graph back
                    now = time.monotonic()
                    optional_deadline = optional_deadline or now + OPTIONAL_GRACE
                    if now > optional_deadline:
                        late = sorted(set(self.procs) - ready)
                        self._log(f"[launch] optional node(s) {late} not ready after {OPTIONAL_GRACE:.0f} s; going on")
                        break
                for name, p in self.procs.items():
                    code = p.popen.poll()
                    if code == 0 and name not in ready:
                        # a short run (a sim with a duration) can finish before its latched status
                        # reaches us on a loaded machine: a clean exit is not a start-up failure
                        self._log(f"[launch] {name} finished (exit 0) before its readiness was observed")
                        ready.add(name)
                    elif code is not None and name not in ready:
                        tail = "\n".join(self.lines.get(name, [])[-15:])
                        raise GraphError(f"node {name!r} exited with code {code} before it became ready:\n{tail}")
                if time.monotonic() > deadline:
                    missing = sorted(set(self.procs) - ready)
                    tails = "".join(f"\n--- {n}:\n" + "\n".join(self.lines.get(n, [])[-10:]) for n in missing)
                    raise GraphError(
                        f"node(s) {missing} did not become ready within {self.graph.ready_timeout} s"
                        f"; their last output:{tails}"
                    )
            self._log(
                f"[launch] {len(ready)} of {len(self.procs)} node(s) ready"
                if len(ready) < len(self.procs)
                else f"[launch] all {len(ready)} node(s) ready"
            )
        finally:
            probe.close()

    # ----------------------------------------------------------- supervision
    def exited(self, required_only: bool = True) -> dict[str, int]:
        """{name: exit code} of the (required) nodes whose process has ended, for callers that
        supervise the graph themselves, such as the graph evaluation."""
        return {
            n: p.popen.returncode
            for n, p in self.procs.items()
            if p.popen.poll() is not None and (p.spec.required or not required_only)
        }

    def supervise(self) -> int:
        """Watch the processes until the graph ends; returns the exit code."""
        while not self._stopping:
            for name, p in list(self.procs.items()):
                code = p.popen.poll()
                if code is None:
                    continue
                spec = p.spec
                if spec.ends_graph and code == 0:
                    self._log(f"[launch] {name} finished: stopping the graph")
                    self.stop()
                    return 0
                if spec.restart and p.restarts < spec.max_restarts:
                    self._log(
                        f"[launch] node {name!r} died (code {code}); restarting ({p.restarts + 1}/{spec.max_restarts})"
                    )
                    restarts = p.restarts + 1
                    self._start(spec).restarts = restarts
                    continue
                if spec.required:
                    self._log(f"[launch] error: required node {name!r} died (exit code {code}); stopping the graph")
                    self.stop()
                    return 1
                self._log(f"[launch] optional node {name!r} exited (code {code})")
                del self.procs[name]
            time.sleep(0.05)
        return 0

    def stop(self) -> None:
        """SIGINT, then SIGTERM, then SIGKILL, each after the grace period."""
        self._stopping = True
        live = list({id(p.popen): p for p in self.procs.values() if p.popen.poll() is None}.values())
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            for p in live:
                if p.popen.poll() is None:
                    try:
                        if p.spec.terminal:
                            p.popen.send_signal(sig)
                        else:
                            os.killpg(p.popen.pid, sig)
                    except ProcessLookupError:
                        pass
            deadline = time.monotonic() + self.graph.grace_period
            while time.monotonic() < deadline and any(p.popen.poll() is None for p in live):
                time.sleep(0.02)
            live = [p for p in live if p.popen.poll() is None]
            if not live:
                break
            self._log(f"[launch] {[p.spec.name for p in live]} ignored {sig.name}")
        for p in self.procs.values():
            for t in p.threads:
                t.join(timeout=1.0)
        shutil.rmtree(self._tmp, ignore_errors=True)

    def run(self) -> int:
        """Start, wait for readiness, supervise; Ctrl-C and SIGTERM stop the graph cleanly."""
        previous = signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
        # started in the background by a non-interactive shell, a process inherits SIGINT ignored,
        # and Python then never raises KeyboardInterrupt: Ctrl-C / SIGINT must still stop the graph
        previous_int = signal.getsignal(signal.SIGINT)
        if previous_int == signal.SIG_IGN:
            signal.signal(signal.SIGINT, signal.default_int_handler)
        try:
            self.start()
            self.wait_ready()
            return self.supervise()
        except GraphError as e:
            self._log(f"[launch] error: {e}")
            self.stop()
            return 1
        except KeyboardInterrupt:
            self._log("[launch] interrupted: stopping the graph")
            self.stop()
            return 0
        finally:
            if not self._stopping:
                self.stop()
            signal.signal(signal.SIGTERM, previous)
            if previous_int == signal.SIG_IGN:
                signal.signal(signal.SIGINT, signal.SIG_IGN)

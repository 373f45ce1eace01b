"""Graph files: which nodes to start, with which parameters.

    name: sim_hold
    nodes:
      - name: sim_bridge          # ROS node name (and log prefix)
        executable: sim_bridge    # console script installed in the venv
        required: true            # its death stops the graph with a non-zero exit
        restart: false            # restart it instead (max_restarts times)
        ends_graph: true          # a clean exit (code 0) ends the whole graph cleanly
        parameters: {mode: lockstep, controller: hold, duration: 10.0}

A graph with a time optimizer and a lower-body node may name the controller they run
(``controller: default`` is ``top_bringup.controllers.DEFAULT_CONTROLLER``, or any controller
text of ``top eval``): its node parameters come first, the nodes' own parameters and the
command line's overrides go on top.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace

import yaml

from top_core.config import from_dict
from top_core.errors import ConfigError


@dataclass(frozen=True)
class NodeSpec:
    name: str
    executable: str
    required: bool = True
    restart: bool = False
    max_restarts: int = 3
    ends_graph: bool = False
    use_sim_time: bool = True
    terminal: bool = False  # the node owns this terminal (stdin/stdout), e.g. keyboard teleop
    # Scheduling priority (nice value, -20..19) for the node's process: a realtime sim is the
    # clock of its graph and should not wait behind the other nodes for a core. Raising it
    # (negative values) needs CAP_SYS_NICE; without it the launcher warns and runs it at 0.
    nice: int = 0
    # Real-time scheduling: SCHED_FIFO at this priority (1-98) for the whole process, set by the
    # process itself before rclpy starts, so the DDS threads inherit it (0: the normal scheduler).
    # A FIFO thread runs ahead of every normal one as soon as it is ready, which is what a
    # control tick needs on a machine without a core to spare. Needs CAP_SYS_NICE or an rtprio
    # limit; without them the node warns and runs on the normal scheduler.
    rt_priority: int = 0
    # CPU affinity: the cores the process may run on (empty: any). A core it may not use is a
    # warning, not an error, so a graph file can name cores another machine lacks.
    cpus: tuple[int, ...] = ()
    # Nodes naming the same process run in one OS process, on one executor (still separate rclpy
    # nodes exchanging topics): fewer processes for two cores to schedule, and no process switch
    # between the nodes of a control tick. "" (the default): a process of its own.
    process: str = ""
    parameters: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not -20 <= self.nice <= 19:
            raise ConfigError(f"node {self.name!r}: nice={self.nice} is outside [-20, 19]")
        if not 0 <= self.rt_priority <= 98:
            raise ConfigError(
                f"node {self.name!r}: rt_priority={self.rt_priority} is outside [0, 98] (0: no SCHED_FIFO)"
            )
        bad = [c for c in self.cpus if not isinstance(c, int) or isinstance(c, bool) or c < 0]
        if bad:
            raise ConfigError(f"node {self.name!r}: cpus {list(self.cpus)} holds {bad}; expected core numbers >= 0")
        if self.process and (self.terminal or self.restart):
            raise ConfigError(
                f"node {self.name!r}: process {self.process!r} groups nodes in one process, which cannot own "
                "the terminal or be restarted alone; give it no process, or terminal/restart false"
            )


@dataclass(frozen=True)
class GraphSpec:
    name: str
    nodes: tuple[NodeSpec, ...]
    ready_timeout: float = 60.0  # s to wait for every node's ready status
    grace_period: float = 5.0  # s between SIGINT, SIGTERM and SIGKILL
    controller: str = ""  # controller text for time_optimizer and lower_body_policy ("" none)
    # How every node process of the graph runs (top_ros.runtime_options): ``executor`` (events |
    # single), ``gc`` (auto | freeze), ``ros_services`` (on | off). The environment's
    # TOP_EXECUTOR / TOP_GC / TOP_ROS_SERVICES, when set, win (to compare a lever on one graph).
    runtime: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        env = runtime_environment(self.runtime, where=f"graph {self.name!r}")
        from top_ros.runtime_options import RuntimeOptions

        RuntimeOptions.from_env(env)  # an unknown value is refused by name, before anything starts
        names = [n.name for n in self.nodes]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ConfigError(f"graph {self.name!r}: duplicate node names {dup}")
        if not self.nodes:
            raise ConfigError(f"graph {self.name!r} has no nodes")
        terminals = [n.name for n in self.nodes if n.terminal]
        if len(terminals) > 1:
            raise ConfigError(f"graph {self.name!r}: only one node can own the terminal, got {terminals}")
        clash = sorted({n.process for n in self.nodes if n.process} & set(names))
        if clash:
            raise ConfigError(f"graph {self.name!r}: process names {clash} are also node names; rename the process")
        for group in {n.process for n in self.nodes if n.process}:
            members = [n for n in self.nodes if n.process == group]
            for key in ("nice", "rt_priority", "cpus"):
                values = {getattr(n, key) for n in members}
                if len(values) > 1:
                    raise ConfigError(
                        f"graph {self.name!r}: the nodes of process {group!r} ask for different {key} "
                        f"{sorted(values)}; one process has one scheduling"
                    )

    def processes(self) -> dict[str, tuple[NodeSpec, ...]]:
        """The OS processes of the graph: a group's name, or a node's own name, to its nodes."""
        out: dict[str, list[NodeSpec]] = {}
        for n in self.nodes:
            out.setdefault(n.process or n.name, []).append(n)
        return {k: tuple(v) for k, v in out.items()}


# the nodes of a control tick after the sim: what a graph may run in one process or at one priority
CONTROL_NODES = ("motion_encoder", "time_optimizer", "upper_body_tracker", "lower_body_policy")

RUNTIME_KEYS = {"executor": "TOP_EXECUTOR", "gc": "TOP_GC", "ros_services": "TOP_ROS_SERVICES"}


def runtime_environment(runtime: dict, where: str = "graph") -> dict[str, str]:
    """The environment variables of a graph's ``runtime`` mapping (YAML's on/off booleans read as
    "on"/"off")."""
    unknown = sorted(set(runtime) - set(RUNTIME_KEYS))
    if unknown:
        raise ConfigError(f"{where}: unknown runtime key(s) {unknown}. Valid keys: {sorted(RUNTIME_KEYS)}")
    env = {}
    for key, value in runtime.items():
        if isinstance(value, bool):
            value = "on" if value else "off"
        env[RUNTIME_KEYS[key]] = str(value)
    return env


GRAPH_DIR = os.path.join(os.path.dirname(__file__), "graphs")


def builtin_graphs() -> list[str]:
    return sorted(f[:-5] for f in os.listdir(GRAPH_DIR) if f.endswith(".yaml"))


def graph_summary(name: str) -> str:
    """The first comment sentence of a built-in graph file: what the graph is for."""
    lines = []
    with open(os.path.join(GRAPH_DIR, f"{name}.yaml"), encoding="utf-8") as f:
        for line in f:
            if not line.startswith("#"):
                break
            lines.append(line.lstrip("#").strip())
    text = " ".join(lines)
    return text.split(". ")[0].rstrip(".") if text else "(no description)"


def load_graph(path_or_name: str, overrides: dict[str, dict] | None = None, controller: str = "") -> GraphSpec:
    """Load a graph file (or a built-in graph by name), with its controller's node parameters
    (``controller`` replaces the file's) and per-node parameter overrides on top."""
    path = path_or_name
    if not os.path.isfile(path):
        candidate = os.path.join(GRAPH_DIR, f"{path_or_name}.yaml")
        if not os.path.isfile(candidate):
            raise ConfigError(
                f"graph {path_or_name!r} is neither a file nor a built-in graph; built-in: {builtin_graphs()}"
            )
        path = candidate
    try:
        with open(path, encoding="utf-8") as f:
            data = yaml.safe_load(f)
    except yaml.YAMLError as e:
        raise ConfigError(f"graph file {path} is not valid YAML: {e}") from None
    spec = from_dict(GraphSpec, data, where=path)
    controller = controller or spec.controller
    base: dict[str, dict] = {}
    if controller:
        from top_bringup.controllers import DEFAULT_CONTROLLER, node_parameters, parse

        base = node_parameters(parse(DEFAULT_CONTROLLER if controller == "default" else controller))
        missing = sorted(set(base) - {n.name for n in spec.nodes})
        if missing:
            raise ConfigError(f"graph {spec.name!r} names controller {controller!r} but has no {missing} node")
    overrides = overrides or {}
    known = {n.name for n in spec.nodes}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ConfigError(f"parameter overrides for unknown node(s) {unknown}; graph nodes: {sorted(known)}")
    nodes = []
    for n in spec.nodes:
        params = {**n.parameters, **base.get(n.name, {}), **overrides.get(n.name, {})}
        nodes.append(NodeSpec(**{**n.__dict__, "parameters": params}))
    return replace(spec, nodes=tuple(nodes), controller=controller)


VIZ_NODE = "viz"


def with_viewer(spec: GraphSpec) -> GraphSpec:
    """``spec`` with MuJoCo's viewer opened by its simulator (sim_bridge ``viewer: true``)."""
    sims = [n for n in spec.nodes if n.executable == "sim_bridge"]
    if not sims:
        raise ConfigError(f"graph {spec.name!r} has no sim_bridge node: --viewer shows the simulator")
    nodes = tuple(
        NodeSpec(**{**n.__dict__, "parameters": {**n.parameters, "viewer": True}}) if n in sims else n
        for n in spec.nodes
    )
    return replace(spec, nodes=nodes)


def with_viz(spec: GraphSpec, port: int) -> GraphSpec:
    """``spec`` plus the viz node (a Foxglove server on 127.0.0.1:``port``, top_bringup.viz_node),
    optional: a viewer never stops the graph once it is up."""
    if any(n.name == VIZ_NODE for n in spec.nodes):
        raise ConfigError(f"graph {spec.name!r} already has a node named {VIZ_NODE!r}; drop --viz or that node")
    if not 0 <= port <= 65535:
        raise ConfigError(f"viz port {port} is outside [0, 65535] (0: any free port)")
    node = NodeSpec(name=VIZ_NODE, executable="viz", required=False, parameters={"port": port})
    return replace(spec, nodes=(*spec.nodes, node))

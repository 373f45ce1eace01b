"""`top bench`: benchmarks (never timed tests). Each figure: min / median / max over repeats.

Writes bench.json and docs/bench.md. Current figures:
- sim_rtf_alone: Simulator.step_control_period in a loop (hold controller), sim s per wall s.
- sim_rtf_lockstep_graph: sim_bridge in lockstep with one commander node answering every
  state with a full-body command (the minimal closed loop over DDS).
- commander_compute_latency: receive state -> publish command in that one commander.
- graph_lockstep / graph_realtime: the full control graph on the demo bag; state-to-command
  latency (a /joint_states arrival to the arrival of the leg /joint_command of the same stamp,
  at one probe), p50/p99, and in lockstep the graph's real-time factor.
- training_env_steps_per_s, inference (onnxruntime and torch, single thread).
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import time
from dataclasses import dataclass

import numpy as np

from top_bringup.graph import CONTROL_NODES


def _stats(values) -> dict:
    v = np.asarray(values, dtype=float)
    return {"min": float(v.min()), "median": float(np.median(v)), "max": float(v.max()), "n": int(v.size)}


@contextlib.contextmanager
def _environ(updates: dict[str, str]):
    """os.environ with ``updates`` for the block, restored after it."""
    saved = {k: os.environ.get(k) for k in updates}
    os.environ.update(updates)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _time_ms(fn, repeats: int, warmup: int = 0) -> dict:
    """min / median / max (ms) of ``repeats`` calls of ``fn`` after ``warmup`` untimed ones."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return _stats(times)


def bench_sim_alone(seconds: float = 10.0, repeats: int = 3) -> dict:
    from top_sim_bridge.config import SimConfig
    from top_sim_bridge.simulator import Simulator

    out = []
    for _ in range(repeats):
        sim = Simulator(SimConfig(controller="hold"))
        t0 = time.perf_counter()
        for _ in range(int(seconds / sim.config.control_period)):
            sim.step_control_period()
        out.append(seconds / (time.perf_counter() - t0))
    return _stats(out)


def bench_lockstep_graph(seconds: float = 10.0, repeats: int = 3) -> tuple[dict, dict]:
    from sensor_msgs.msg import JointState

    from top_bringup.graph import GraphSpec, NodeSpec
    from top_bringup.launcher import Launcher
    from top_core.robots import get_robot
    from top_msgs.msg import JointCommand
    from top_ros import qos
    from top_ros.probe import Probe

    robot = get_robot()
    rtf, lat = [], []
    for _ in range(repeats):
        probe = Probe("bench_commander", background=False)
        node = probe.node
        pub = node.create_publisher(JointCommand, "/joint_command", qos.CONTROL)
        names = list(robot.joint_names)
        q = robot.default_positions.tolist()
        state = {"last": None, "first_wall": None, "t": 0.0, "lat": []}

        def answer(js, state=state, pub=pub, names=names, q=q):
            key = (js.header.stamp.sec, js.header.stamp.nanosec)
            if key == state["last"]:
                return
            state["last"] = key
            t_recv = time.perf_counter()
            pub.publish(JointCommand(header=js.header, joint_names=names, position=q))
            state["lat"].append(time.perf_counter() - t_recv)
            state["t"] = js.header.stamp.sec + js.header.stamp.nanosec * 1e-9
            if state["first_wall"] is None and state["t"] > 0:
                state["first_wall"] = time.perf_counter()
                state["t0"] = state["t"]

        node.create_subscription(JointState, "/joint_states", answer, qos.CONTROL)
        spec = GraphSpec(
            name="bench_lockstep",
            nodes=(
                NodeSpec(
                    name="sim_bridge",
                    executable="sim_bridge",
                    use_sim_time=False,
                    parameters={"mode": "lockstep", "controller": "external", "duration": seconds + 1.0},
                ),
            ),
        )
        launcher = Launcher(spec, log=lambda _: None)
        launcher.start()
        try:
            launcher.wait_ready()
            deadline = time.monotonic() + 10 * seconds + 60
            while state["t"] < seconds and time.monotonic() < deadline:
                probe.spin_once(timeout_sec=0.01)
            wall = time.perf_counter() - state["first_wall"]
            rtf.append((state["t"] - state["t0"]) / wall)
            lat.extend(state["lat"])
        finally:
            launcher.stop()
            probe.close()
    lat_ms = np.array(lat) * 1e3
    return _stats(rtf), {
        "p50_ms": float(np.percentile(lat_ms, 50)),
        "p99_ms": float(np.percentile(lat_ms, 99)),
        "note": "commander-side compute only (receive state -> publish command)",
    }


def bench_graph_latency(
    mode: str,
    seconds: float = 10.0,
    processes: dict | None = None,
    sim_nice: int = 0,
    control_period: float = 0.02,
    scheduling: dict[str, dict] | None = None,
) -> dict:
    """The full control graph (sim_bridge, bag_player, [motion_encoder], time_optimizer,
    upper_body_tracker, lower_body_policy) on the demo bag: wall time from the arrival of a
    /joint_states message to the arrival of the leg /joint_command that answers it (same stamp),
    both seen by one probe node, p50/p99; in lockstep also the graph's real-time factor.

    ``control_period`` 0.01: the graph at 100 Hz (the paper's rate): the sim, the time optimizer
    and the upper-body tracker tick every 0.01 s; the networks trained at 0.02 s (TOP, the lower
    body) run on every other tick at their own period and hold their output in between.

    ``scheduling``: node name -> NodeSpec fields (``rt_priority``, ``cpus``) for that node."""
    from top_bringup.graph import GraphSpec, NodeSpec
    from top_bringup.graph_eval import control_graph, with_control_period
    from top_bringup.latency import StateToCommandLatency, answer_latency_summary
    from top_bringup.launcher import Launcher
    from top_core.robots import get_robot
    from top_msgs.msg import SimStatus
    from top_policies.evaluation.runner import ControllerSpec, default_dirs
    from top_ros import qos
    from top_ros.probe import Probe

    root = os.environ.get("TOP_ROOT", ".")
    dirs = default_dirs()
    text = "top" if os.path.isfile(os.path.join(dirs["top_dir"], "policy.onnx")) else "fixed:0.01"
    spec = ControllerSpec.parse(text, **dirs)
    bag = os.path.join(root, "bags", "demo_T")
    base = with_control_period(control_graph(spec, bag, processes=processes), control_period)
    nodes = []
    for n in base.nodes:
        if n.name == "sim_bridge":
            n = NodeSpec(**{**n.__dict__, "nice": sim_nice, "parameters": {**n.parameters, "mode": mode}})
        if n.name == "bag_player":
            n = NodeSpec(**{**n.__dict__, "parameters": {**n.parameters, "wait_for_subscribers": 1, "loop": True}})
        if n.name == "time_optimizer":
            n = NodeSpec(**{**n.__dict__, "parameters": {**n.parameters, "wait_for_reference": False}})
        if scheduling and n.name in scheduling:
            n = NodeSpec(**{**n.__dict__, **scheduling[n.name]})
        nodes.append(n)
    graph = GraphSpec(name=f"bench_{mode}", nodes=tuple(nodes), ready_timeout=120.0, grace_period=3.0)
    probe = Probe("bench_probe", background=False)
    node = probe.node
    latency = StateToCommandLatency(node, get_robot().leg_joint_names)

    def sim_span() -> float:
        return latency.last_state[0] - latency.first_state[0] if latency.first_state else -1.0

    status = {}
    statuses = []

    def on_status(m):
        status.update(deadline_misses=int(m.deadline_misses), ticks=int(m.control_ticks))
        if latency.first_state is not None:  # the ticks the probe measures
            statuses.append(m)

    node.create_subscription(SimStatus, "/sim/status", on_status, qos.OBSERVE)
    launcher = Launcher(graph, log=lambda _: None)
    launcher.start()
    try:
        launcher.wait_ready()
        t_end = time.monotonic() + 20 * seconds + 60
        while sim_span() < seconds and time.monotonic() < t_end:
            probe.spin_once(timeout_sec=0.01)
    finally:
        launcher.stop()
        probe.close()
    lat = latency.summary()
    out = {"controller": text, "control_period": control_period, **{k: lat[k] for k in ("samples", "p50_ms", "p99_ms")}}
    if latency.first_state and latency.last_state[1] > latency.first_state[1]:
        out["rtf"] = sim_span() / (latency.last_state[1] - latency.first_state[1])
    if status:
        out.update(status)
    at_sim = answer_latency_summary(statuses)
    out.update(sim_p50_ms=at_sim["p50_ms"], sim_p99_ms=at_sim["p99_ms"], sim_unanswered=at_sim["unanswered"])
    return out


# Realtime levers, measured one at a time on the full TOP graph (bench_levers): the environment
# of every node process (top_ros.runtime_options), the process layout, the sim's priority, the
# real-time scheduling and CPU affinity of the control loop's processes, and the control period
# (0.02 s; 0.01 s: the paper's 100 Hz, the networks at their own 0.02 s).
# SCHED_FIFO: the sim (the graph's clock) above the nodes of a control tick; the bag player and
# the benchmark's probe stay on the normal scheduler
FIFO = {"sim_bridge": {"rt_priority": 50}, **{n: {"rt_priority": 40} for n in CONTROL_NODES}}
# affinity: the sim on one core, the control tick's nodes (which run one after the other) on the other
AFFINITY = {"sim_bridge": {"cpus": (1,)}, **{n: {"cpus": (0,)} for n in CONTROL_NODES}}
LEAN = {"TOP_EXECUTOR": "events", "TOP_GC": "freeze", "TOP_ROS_SERVICES": "off"}


@dataclass(frozen=True)
class Lever:
    label: str
    env: dict
    chain: bool = False  # the control chain's nodes in one process
    sim_nice: int = 0
    period: float = 0.02
    scheduling: dict | None = None


def _merge(*parts: dict) -> dict:
    out: dict = {}
    for part in parts:
        for node, fields in part.items():
            out.setdefault(node, {}).update(fields)
    return out


LEVERS = (
    Lever("baseline (one process per node, SingleThreadedExecutor)", {"TOP_EXECUTOR": "single"}),
    Lever("EventsExecutor", {"TOP_EXECUTOR": "events"}),
    Lever("gc.freeze after load, no collection inside a callback", {"TOP_EXECUTOR": "single", "TOP_GC": "freeze"}),
    Lever("no parameter services, no /rosout", {"TOP_EXECUTOR": "single", "TOP_ROS_SERVICES": "off"}),
    Lever("control chain in one process", {"TOP_EXECUTOR": "single"}, chain=True),
    Lever("sim at nice -10", {"TOP_EXECUTOR": "single"}, sim_nice=-10),
    Lever("SCHED_FIFO: sim 50, control nodes 40", {"TOP_EXECUTOR": "single"}, scheduling=FIFO),
    Lever("CPU affinity: sim on core 1, control nodes on core 0", {"TOP_EXECUTOR": "single"}, scheduling=AFFINITY),
    Lever("EventsExecutor + gc.freeze + no parameter services or /rosout", LEAN),
    Lever("EventsExecutor + control chain in one process", {"TOP_EXECUTOR": "events"}, chain=True),
    Lever("EventsExecutor + gc.freeze + no services + SCHED_FIFO", LEAN, scheduling=FIFO),
    Lever("EventsExecutor + gc.freeze + no services + SCHED_FIFO + affinity", LEAN, scheduling=_merge(FIFO, AFFINITY)),
    Lever("all of the above but affinity, chain in one process", LEAN, chain=True, sim_nice=-10, scheduling=FIFO),
    Lever("100 Hz: baseline", {"TOP_EXECUTOR": "single"}, period=0.01),
    Lever("100 Hz: EventsExecutor", {"TOP_EXECUTOR": "events"}, period=0.01),
    Lever("100 Hz: EventsExecutor + gc.freeze + no services + SCHED_FIFO", LEAN, period=0.01, scheduling=FIFO),
)


def bench_levers(seconds: float = 20.0, only: str | None = None) -> list[dict]:
    """The realtime full TOP graph under each lever of LEVERS (those whose label contains
    ``only``, when given): state-to-command latency p50 / p99 and the sim's missed deadlines over
    ``seconds`` of sim time."""
    from top_bringup.graph_eval import CONTROL_CHAIN

    rows = []
    for lever in LEVERS:
        if only and only not in lever.label:
            continue
        # (the control chain's process is CONTROL_NODES: one scheduling, as a process group needs)
        with _environ(lever.env):  # the launcher's node processes inherit it
            r = bench_graph_latency(
                "realtime",
                seconds,
                CONTROL_CHAIN if lever.chain else None,
                lever.sim_nice,
                lever.period,
                lever.scheduling,
            )
        rows.append({"lever": lever.label, **r})
        print(f"[bench levers] {lever.label}: {r}", flush=True)
    return rows


def levers_markdown(rows: list[dict]) -> str:
    lines = [
        "| lever | period (ms) | probe p50 (ms) | probe p99 (ms) | sim p50 (ms) | sim p99 (ms) "
        "| deadline misses | ticks |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        misses = r.get("deadline_misses")
        ticks = r.get("ticks")
        share = f" ({100 * misses / ticks:.2f} %)" if misses is not None and ticks else ""
        period = 1e3 * r.get("control_period", 0.02)
        lines.append(
            f"| {r['lever']} | {period:.0f} | {r['p50_ms']:.2f} | {r['p99_ms']:.2f} | "
            f"{r.get('sim_p50_ms', float('nan')):.2f} | {r.get('sim_p99_ms', float('nan')):.2f} | "
            f"{misses}{share} | {ticks} |"
        )
    return "\n".join(lines)


def bench_inference(repeats: int = 2000) -> dict:
    """Per-module latency (ms), single thread, onnxruntime and torch, for the trained models present."""
    from top_policies.lower_body.runtime import session

    root = os.environ.get("TOP_ROOT", ".")
    models = {
        "vae_encoder": os.path.join(root, "models", "vae", "encoder.onnx"),
        "lower_body_policy": os.path.join(root, "models", "lower_body", "policy.onnx"),
        "lower_body_policy_no_prior": os.path.join(root, "models", "lower_body_no_prior", "policy.onnx"),
        "top_policy": os.path.join(root, "models", "top", "policy.onnx"),
        "top_policy_no_prior": os.path.join(root, "models", "top_no_prior", "policy.onnx"),
        "top_policy_no_chunk": os.path.join(root, "models", "top_no_chunk", "policy.onnx"),
    }
    out = {}
    for name, path in models.items():
        if not os.path.isfile(path):
            out[name] = {"missing": path}
            continue
        sess = session(path)
        inp = sess.get_inputs()[0]
        shape = [1 if not isinstance(d, int) else d for d in inp.shape]
        feed = {inp.name: np.zeros(shape, dtype=np.float32)}
        onnx_ms = _time_ms(lambda sess=sess, feed=feed: sess.run(None, feed), repeats, warmup=50)
        torch_ms = (
            _vae_torch_latency(os.path.dirname(path), shape, repeats)
            if name == "vae_encoder"
            else _torch_latency(path, repeats)
        )
        out[name] = {"onnxruntime_ms": onnx_ms, "torch_ms": torch_ms}
    return out


def _vae_torch_latency(model_dir: str, shape: list[int], repeats: int) -> dict:
    """The VAE encoder in torch (MotionVAE from vae.pt; the graph that encoder.onnx exports)."""
    import torch

    from top_core.config import load_yaml
    from top_core.robots import get_robot
    from top_policies.vae.config import VaeConfig
    from top_policies.vae.export import EncoderGraph
    from top_policies.vae.model import MotionVAE

    torch.set_num_threads(1)
    cfg = load_yaml(VaeConfig, os.path.join(model_dir, "config.yaml"))
    vae = MotionVAE(cfg.model, len(get_robot(cfg.robot).upper_joint_names))
    vae.load_state_dict(torch.load(os.path.join(model_dir, "vae.pt"), map_location="cpu", weights_only=False)["model"])
    enc = EncoderGraph(vae).eval()
    x = torch.zeros(shape)
    with torch.inference_mode():
        return _time_ms(lambda: enc(x), repeats, warmup=20)


def _torch_latency(onnx_path: str, repeats: int) -> dict:
    """The same network in torch, rebuilt from the ONNX graph's weights (an MLP of Gemm/MatMul, Add,
    Sub, Div, Mul, Elu, Relu); other graphs (the VAE's convolutions) report "unsupported"."""
    import onnx
    import torch
    from onnx import numpy_helper

    torch.set_num_threads(1)
    m = onnx.load(onnx_path)
    inits = {i.name: torch.from_numpy(numpy_helper.to_array(i).copy()) for i in m.graph.initializer}
    inp = m.graph.input[0].type.tensor_type.shape.dim
    dims = [d.dim_value or 1 for d in inp]
    x = torch.zeros(dims)
    ops = [n for n in m.graph.node]

    def forward(t):
        env = {m.graph.input[0].name: t}
        for n in ops:
            a = [env.get(i, inits.get(i)) for i in n.input]
            if n.op_type == "Gemm":
                trans_b = any(at.name == "transB" and at.i == 1 for at in n.attribute)
                w = a[1].T if trans_b else a[1]
                y = a[0] @ w + (a[2] if len(a) > 2 else 0)
            elif n.op_type == "MatMul":
                y = a[0] @ a[1]
            elif n.op_type == "Add":
                y = a[0] + a[1]
            elif n.op_type == "Sub":
                y = a[0] - a[1]
            elif n.op_type == "Div":
                y = a[0] / a[1]
            elif n.op_type == "Mul":
                y = a[0] * a[1]
            elif n.op_type == "Elu":
                y = torch.nn.functional.elu(a[0])
            elif n.op_type == "Relu":
                y = torch.relu(a[0])
            else:
                return None
            env[n.output[0]] = y
        return env[m.graph.output[0].name]

    with torch.inference_mode():
        if forward(x) is None:
            return {"unsupported": "graph has ops beyond an MLP"}
        return _time_ms(lambda: forward(x), repeats)


def bench_training_env(ticks: int = 200, repeats: int = 3) -> dict:
    """Lower-body training environment: policy steps per second (64 envs, 2 rollout threads, zero
    actions, clips of bags/eval_M), without the PPO update."""
    from top_motion.bag import load_clips
    from top_policies.lower_body.config import LowerBodyEnvConfig
    from top_policies.lower_body.env import LowerBodyEnv, MotionLibrary

    root = os.environ.get("TOP_ROOT", ".")
    lib = MotionLibrary.from_clips(load_clips(os.path.join(root, "bags", "eval_M"))[:20])
    env = LowerBodyEnv(LowerBodyEnvConfig(num_envs=64, use_latent=False), lib)
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(ticks):
            env.step(np.zeros((64, 12)))
        rates.append(ticks * 64 / (time.perf_counter() - t0))
    return _stats(rates)


def bench_message_construction(n: int = 5000) -> dict:
    """Microseconds to build the sim's 29-joint /joint_states message, its three arrays given as
    Python lists (``ndarray.tolist()``, what the sim does), as ``array.array`` from the numpy
    buffer, and as numpy arrays assigned directly (rclpy converts them)."""
    import array

    from sensor_msgs.msg import JointState

    from top_core.robots import get_robot

    names = list(get_robot().joint_names)
    q = np.linspace(-1.0, 1.0, len(names))
    ways = {
        "tolist": lambda a: a.tolist(),
        "array.array": lambda a: array.array("d", a.tobytes()),
        "numpy": lambda a: a,
    }
    out = {}
    for label, conv in ways.items():
        t0 = time.perf_counter()
        for _ in range(n):
            js = JointState()
            js.name = names
            js.position, js.velocity, js.effort = conv(q), conv(q), conv(q)
        out[label] = (time.perf_counter() - t0) / n * 1e6
    return out


def bench_retargeting(seconds: float = 4.0, repeats: int = 3) -> dict:
    """Live retargeting (calibration once, then IK on mink + daqp and the filter per frame) of the
    recorded operator bags/teleop's fast_wave at 100 Hz: frames per second of wall time and of
    this thread's CPU time (the two differ by what the rest of the machine takes)."""
    from top_motion.kinematics import UpperBodyKinematics
    from top_teleop.retarget import Retargeter
    from top_teleop.sample_motion import fast_wave

    rec = fast_wave(duration=seconds + 1.0)
    kin = UpperBodyKinematics()
    poses = [rec.pose_at(1.0 + i / 100.0) for i in range(int(seconds * 100))]
    wall, cpu = [], []
    for _ in range(repeats):
        rt = Retargeter(kinematics=kin)
        rt.calibrate([rec.pose_at(0.0)] * 10)
        t0, c0 = time.perf_counter(), time.thread_time()
        for p in poses:
            rt.step(p, 0.01)
        wall.append(len(poses) / (time.perf_counter() - t0))
        cpu.append(len(poses) / (time.thread_time() - c0))
    return {"wall_hz": _stats(wall), "cpu_hz": _stats(cpu)}


def bench_viewer(seconds: float = 10.0, repeats: int = 3) -> dict:
    """The simulator alone, stepped as fast as it goes, without and with MuJoCo's viewer synced at
    30 Hz of wall time (on the desktop's display, else on an Xvfb started here): real-time factors.
    The viewer draws in its own thread; on a machine without a GPU (Mesa's software renderer)
    that thread takes CPU time from everything else."""
    from top_bringup.xdisplay import any_display, xvfb_problem
    from top_sim_bridge.config import SimConfig
    from top_sim_bridge.simulator import Simulator
    from top_sim_bridge.viewer import LiveViewer

    if not os.environ.get("DISPLAY") and xvfb_problem():
        return {"unavailable": f"no display: {xvfb_problem()}"}
    out: dict[str, list[float]] = {"without": [], "with": []}

    def run(sim, viewer) -> float:
        t0 = time.perf_counter()
        for _ in range(int(seconds / sim.config.control_period)):
            sim.step_control_period()
            if viewer is not None:
                viewer.maybe_sync(time.monotonic())
        return seconds / (time.perf_counter() - t0)

    with any_display() as name, _environ({"DISPLAY": name}):
        for _ in range(repeats):
            out["without"].append(run(Simulator(SimConfig(controller="hold")), None))
        # one window for every repeat: GLFW cannot be started again in a process once a passive
        # viewer has closed it
        sim = Simulator(SimConfig(controller="hold"))
        viewer = LiveViewer(sim.model, sim.data, 30.0, sim.robot.base_body)
        try:
            for _ in range(repeats):
                out["with"].append(run(sim, viewer))
        finally:
            viewer.close()
    return {"rtf_without": _stats(out["without"]), "rtf_with": _stats(out["with"])}


def run(out_json: str = "bench.json", out_md: str = "docs/bench.md", quick: bool = False) -> dict:
    secs, reps = (3.0, 2) if quick else (10.0, 3)
    results = {
        "machine": {
            "cpu": platform.processor() or platform.machine(),
            "cores": os.cpu_count(),
            "python": platform.python_version(),
        },
        "sim_rtf_alone": bench_sim_alone(secs, reps),
    }
    results["sim_rtf_lockstep_graph"], results["commander_compute_latency"] = bench_lockstep_graph(secs, reps)
    results["graph_lockstep"] = bench_graph_latency("lockstep", secs)
    results["graph_realtime"] = bench_graph_latency("realtime", secs)
    results["training_env_steps_per_s"] = bench_training_env(100 if quick else 200, reps)
    results["inference"] = bench_inference(200 if quick else 2000)
    results["retargeting"] = bench_retargeting(2.0 if quick else 4.0, reps)
    results["viewer"] = bench_viewer(secs, reps)
    results["message_construction_us"] = bench_message_construction()
    results["levers"] = bench_levers(2 * secs)
    with open(out_json, "w", encoding="utf-8") as f:
        json.dump(results, f, indent=2)
    os.makedirs(os.path.dirname(out_md) or ".", exist_ok=True)
    rows = ["| figure | min | median | max | n |", "|---|---|---|---|---|"]
    for key in ("sim_rtf_alone", "sim_rtf_lockstep_graph"):
        s = results[key]
        rows.append(f"| {key} (sim s / wall s) | {s['min']:.2f} | {s['median']:.2f} | {s['max']:.2f} | {s['n']} |")
    lat = results["commander_compute_latency"]
    rows.append(f"| commander compute latency p50 / p99 (ms) | | {lat['p50_ms']:.3f} / {lat['p99_ms']:.3f} | | |")
    for key in ("graph_lockstep", "graph_realtime"):
        g = results[key]
        rows.append(
            f"| full graph ({g['controller']}), {key.split('_')[1]}: state-to-command latency p50 / p99 (ms), "
            f"{g['samples']} ticks | | {g['p50_ms']:.2f} / {g['p99_ms']:.2f} | | |"
        )
        if key == "graph_lockstep" and "rtf" in g:
            rows.append(f"| full graph real-time factor, lockstep (sim s / wall s) | | {g['rtf']:.2f} | | 1 |")
    s = results["training_env_steps_per_s"]
    rows.append(
        f"| training env steps/s (64 envs, 2 threads) | {s['min']:.0f} | {s['median']:.0f} | {s['max']:.0f} "
        f"| {s['n']} |"
    )
    for name, r in results["inference"].items():
        if "missing" in r:
            rows.append(f"| {name} inference | not trained yet | | | |")
            continue
        o = r["onnxruntime_ms"]
        rows.append(f"| {name} onnxruntime (ms) | {o['min']:.4f} | {o['median']:.4f} | {o['max']:.4f} | {o['n']} |")
        t = r["torch_ms"]
        if "median" in t:
            rows.append(f"| {name} torch (ms) | {t['min']:.4f} | {t['median']:.4f} | {t['max']:.4f} | {t['n']} |")
        else:
            rows.append(f"| {name} torch (ms) | {t.get('unsupported', '')} | | | |")
    for kind in ("wall_hz", "cpu_hz"):
        r = results["retargeting"][kind]
        rows.append(
            f"| retargeting (mink IK + filter) frames/s, {kind.split('_')[0]} time | {r['min']:.0f} | "
            f"{r['median']:.0f} | {r['max']:.0f} | {r['n']} |"
        )
    v = results["viewer"]
    if "unavailable" in v:
        rows.append(f"| sim alone with MuJoCo's viewer | {v['unavailable']} | | | |")
    else:
        for kind in ("without", "with"):
            r = v[f"rtf_{kind}"]
            rows.append(
                f"| sim alone (sim s / wall s), {kind} MuJoCo's viewer at 30 Hz | {r['min']:.2f} | "
                f"{r['median']:.2f} | {r['max']:.2f} | {r['n']} |"
            )
    m = results["message_construction_us"]
    rows.append(
        "| /joint_states message construction (us): lists / array.array / numpy | | "
        f"{m['tolist']:.1f} / {m['array.array']:.1f} / {m['numpy']:.1f} | | |"
    )
    rows.append("| paper (RTX 4090): VAE / RL / TOP / total (ms) | | 1.01 / 1.74 / 1.86 / 4.62 | | |")
    rows.append("| paper (edge CPU): total (ms); control loop | | 4.88; 100 Hz | | |")
    md = "\n".join(rows) + f"\n\nMachine: {results['machine']}. Generated by `make bench`.\n"
    md += (
        "\nRealtime levers, one at a time, on the full graph above (state-to-command latency and the sim's "
        f"missed deadlines over {2 * secs:.0f} s of sim time):\n\n" + levers_markdown(results["levers"]) + "\n"
    )
    with open(out_md, "w", encoding="utf-8") as f:
        f.write(md)
    print(md)
    return results

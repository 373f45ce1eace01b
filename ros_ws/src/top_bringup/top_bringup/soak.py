"""`top soak`: a long realtime run of the control graph; reports the control loop's missed
deadlines, the state-to-command latency (measured by the sim, ``SimStatus.answer_latency``)
and every node's memory over time (flat memory = no leak).

    top soak --minutes 10 [--graph pipeline|teleop] [--controller top] [--control-period 0.01] [--out docs/soak.md]

Default graph: the pipeline (bag player looping the demo bag, encoder, time optimizer in fixed
mode, upper-body PD, lower-body policy) with the sim in realtime mode. ``--control-period 0.01``
runs it at 100 Hz, the networks at the 0.02 s they were trained at
(:func:`top_bringup.graph_eval.with_control_period`). The executor is the one of
``TOP_EXECUTOR`` (``top_ros.runtime_options``), recorded with the result.
"""

from __future__ import annotations

import json
import os
import threading
import time

import numpy as np
import psutil

OBSERVER_PRIORITY = 30  # below the teleop graph's control nodes (40) and sim (50)


def run(
    minutes: float = 10.0,
    graph_name: str = "pipeline",
    out_md: str = "docs/soak.md",
    out_json: str = "soak.json",
    overrides: dict | None = None,
    control_period: float = 0.02,
    command: str = "make soak",
    controller: str = "",
) -> dict:
    from top_bringup.graph import load_graph
    from top_bringup.graph_eval import with_control_period
    from top_bringup.latency import StateToCommandLatency, answer_latency_summary
    from top_bringup.launcher import Launcher
    from top_bringup.monitor import GraphMonitor
    from top_core.robots import get_robot
    from top_core.scheduling import fifo_scheduling
    from top_ros.probe import Probe
    from top_ros.runtime_options import RuntimeOptions

    executor = RuntimeOptions.from_env().executor

    # the motion never runs out: the bag player loops its bag, a teleop file source its file
    ov = {"sim_bridge": {"mode": "realtime"}, "bag_player": {"loop": True}, "teleop": {"file_loop": True}}
    for k, v in (overrides or {}).items():
        ov.setdefault(k, {}).update(v)
    names = {n.name for n in load_graph(graph_name).nodes}
    graph = load_graph(graph_name, {k: v for k, v in ov.items() if k in names}, controller=controller)
    graph = with_control_period(graph, control_period)
    launcher = Launcher(graph, quiet_nodes=True)
    monitor = GraphMonitor("soak_monitor")
    # the observer's view of the latency (a /joint_states message to the leg command answering
    # it), from a probe whose threads run under SCHED_FIFO below the graph's control nodes, so
    # that its own scheduling is not in the figure (where permitted; the record says)
    with fifo_scheduling(OBSERVER_PRIORITY) as observer_fifo:
        probe = Probe("soak_latency")
        with probe.lock:
            observer = StateToCommandLatency(probe.node, get_robot().leg_joint_names)
    samples: dict[str, list[tuple[float, float]]] = {}
    code = {}
    launcher.start()
    try:
        launcher.wait_ready()
        sup = threading.Thread(target=lambda: code.setdefault("rc", launcher.supervise()), daemon=True)
        sup.start()
        t0 = time.monotonic()
        while time.monotonic() - t0 < minutes * 60 and sup.is_alive():
            for name, p in launcher.procs.items():
                try:
                    rss = psutil.Process(p.popen.pid).memory_info().rss / 2**20
                except psutil.NoSuchProcess:
                    continue
                samples.setdefault(name, []).append((time.monotonic() - t0, rss))
            time.sleep(5.0)
    finally:
        launcher.stop()
        time.sleep(0.2)
        status = monitor.status[-1] if monitor.status else None
        monitor.close()
        probe.close()
    mem = {}
    for name, pts in samples.items():
        t = np.array([p[0] for p in pts]) / 60.0
        m = np.array([p[1] for p in pts])
        half = len(m) // 2
        slope = float(np.polyfit(t[half:], m[half:], 1)[0]) if len(m) >= 4 else float("nan")
        mem[name] = {
            "start_mb": round(float(m[0]), 1),
            "end_mb": round(float(m[-1]), 1),
            "max_mb": round(float(m.max()), 1),
            "slope_second_half_mb_per_min": round(slope, 3),
        }
    ticks = int(status.control_ticks) if status else 0
    misses = int(status.deadline_misses) if status else 0
    result = {
        "minutes": minutes,
        "graph": graph_name,
        "controller": controller or graph.controller,
        "control_period": control_period,
        "executor": executor,
        "control_ticks": ticks,
        "deadline_misses": misses,
        "miss_share": misses / max(ticks, 1),
        "latency": answer_latency_summary(monitor.status),
        "observer_latency": {**observer.summary(), "observer_sched_fifo": observer_fifo},
        "fallen": bool(status.fallen) if status else None,
        "memory": mem,
        "launcher_exit": code.get("rc"),
    }
    with open(out_json, "w", encoding="utf-8") as f:
        json.dump(result, f, indent=2)
    rows = [
        f"Soak: {minutes:g} min realtime run of graph `{graph_name}` (controller {result['controller'] or '-'}) "
        f"at {1 / control_period:.0f} Hz "
        f"(executor: {executor}): {ticks} control ticks, {misses} missed deadlines "
        f"({100 * result['miss_share']:.2f}%), fallen: {result['fallen']}.",
        "",
        "State-to-command latency, measured by the sim where the loop closes (from publishing a state's "
        "/joint_states to reading the command that completes its answer, `SimStatus.answer_latency`; it "
        "includes the sim's own publishing of the rest of that state): "
        f"p50 {result['latency']['p50_ms']:.2f} ms, p99 {result['latency']['p99_ms']:.2f} ms, "
        f"max {result['latency']['max_ms']:.2f} ms over {result['latency']['samples']} answered ticks; "
        f"{result['latency']['unanswered']} ticks not answered in full before the next (start-up included). "
        "Seen by an observer (a /joint_states message to the leg command answering it, at a probe "
        f"{'under SCHED_FIFO ' + str(OBSERVER_PRIORITY) if observer_fifo else 'on the normal scheduler'}): "
        f"p50 {result['observer_latency']['p50_ms']:.2f} ms, p99 {result['observer_latency']['p99_ms']:.2f} ms, "
        f"max {result['observer_latency']['max_ms']:.2f} ms over {result['observer_latency']['samples']} ticks.",
        "",
        "| node | RSS start (MB) | end (MB) | max (MB) | slope, second half (MB/min) |",
        "|---|---|---|---|---|",
    ]
    for name, m in mem.items():
        rows.append(
            f"| {name} | {m['start_mb']} | {m['end_mb']} | {m['max_mb']} | {m['slope_second_half_mb_per_min']} |"
        )
    os.makedirs(os.path.dirname(out_md) or ".", exist_ok=True)
    with open(out_md, "w", encoding="utf-8") as f:
        f.write("\n".join(rows) + f"\n\nGenerated by `{command}`.\n")
    print("\n".join(rows))
    return result

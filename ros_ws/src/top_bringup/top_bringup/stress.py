"""`top demo-stress`: ``top demo`` run again and again under load, to show that start-up cannot
hang and that lockstep results do not depend on the load.

    top demo-stress --runs 20 [--seconds 3] [--busy 2] [--no-other-graph] [--out docs/figures/demo_stress]

The load, for the whole series: ``--busy`` processes spinning on the CPU, and (unless
``--no-other-graph``) another graph, ``top launch sim_hold`` in real time, in another ROS
domain. Each run is a fresh ``top demo`` process with a timeout; the series records, per run,
its exit status, wall time and the demo's metrics, and writes ``<out>.json`` and ``<out>.png``
(wall time per run, coloured by outcome). Every lockstep run of the same clip must print the
same table: ``identical_metrics`` says whether they did.
"""

from __future__ import annotations

import argparse
import glob
import json
import multiprocessing
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field


def _spin(stop, parent: int) -> None:
    x = 0
    while not stop.is_set():
        for _ in range(100_000):
            x = (x * 7 + 1) % 1_000_003
        if os.getppid() != parent:  # the series was killed without stopping its load
            return


@dataclass
class Load:
    """Busy processes and a realtime graph in another ROS domain, started and stopped together."""

    busy: int = 2
    other_graph: bool = True
    other_domain: int = 0
    _stop: object = None
    _procs: list = field(default_factory=list)
    _graph: subprocess.Popen | None = None

    def __enter__(self) -> Load:
        ctx = multiprocessing.get_context("spawn")
        self._stop = ctx.Event()
        for _ in range(self.busy):
            p = ctx.Process(target=_spin, args=(self._stop, os.getpid()), daemon=True)
            p.start()
            self._procs.append(p)
        if self.other_graph:
            env = dict(os.environ, ROS_DOMAIN_ID=str(self.other_domain))
            self._graph = subprocess.Popen(
                [_top(), "launch", "sim_hold"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
            )
        return self

    def other_graph_alive(self) -> bool:
        return self._graph is not None and self._graph.poll() is None

    def __exit__(self, *exc) -> None:
        if self._graph is not None and self._graph.poll() is None:
            self._graph.send_signal(signal.SIGTERM)  # the launcher stops its nodes on SIGTERM
            try:
                self._graph.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self._graph.kill()
                self._graph.wait()
        self._stop.set()
        for p in self._procs:
            p.join(timeout=5)
            if p.is_alive():
                p.kill()


def _top() -> str:
    from top_bringup.launcher import executable_path

    return executable_path("top")


def _demo_once(out: str, seconds: float | None, timeout: float) -> dict:
    cmd = [_top(), "demo", "--out", out] + (["--seconds", str(seconds)] if seconds is not None else [])
    t0 = time.monotonic()
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        rc, tail = r.returncode, (r.stdout + r.stderr)[-2000:]
    except subprocess.TimeoutExpired as e:
        rc = None
        tail = ((e.stdout or b"").decode(errors="replace") + (e.stderr or b"").decode(errors="replace"))[-2000:]
    wall = time.monotonic() - t0
    folders = sorted(glob.glob(os.path.join(out, "*", "metrics.json")))
    metrics = None
    if rc == 0 and folders:
        with open(folders[-1], encoding="utf-8") as f:
            metrics = json.load(f)["metrics"]
    run = {"exit_code": rc, "timed_out": rc is None, "wall_s": round(wall, 1), "metrics": metrics}
    if rc != 0:
        run["output_tail"] = tail
    return run


def series(runs: int, seconds: float | None, busy: int, other_graph: bool, work: str, timeout: float = 900.0) -> dict:
    """``runs`` demos under the load; the record of each and whether their metrics agree."""
    base = int(os.environ.get("ROS_DOMAIN_ID", "0"))
    load = Load(busy=busy, other_graph=other_graph, other_domain=(base + 1) % 102)
    results = []
    with load:
        for i in range(runs):
            results.append(_demo_once(os.path.join(work, f"run_{i:02d}"), seconds, timeout))
            results[-1]["other_graph_running"] = load.other_graph_alive() if other_graph else None
            print(
                f"[demo-stress] run {i + 1}/{runs}: exit {results[-1]['exit_code']}, {results[-1]['wall_s']} s",
                flush=True,
            )
    done = [r for r in results if r["exit_code"] == 0]
    differences = metric_differences([r["metrics"] for r in done])
    return {
        "runs": runs,
        "completed": len(done),
        "seconds_of_clip": seconds,
        "load": {"busy_processes": busy, "other_graph": "top launch sim_hold" if other_graph else None},
        "cpu_count": os.cpu_count(),
        "identical_metrics": bool(done) and not differences,
        "differences": differences,
        "wall_s": [r["wall_s"] for r in results],
        "results": results,
    }


def metric_differences(tables: list[dict]) -> list[dict]:
    """Where the completed runs' tables disagree with the first: one row per (run, controller,
    metric) with both values, in run order (empty when every table is the same)."""
    out = []
    first = tables[0] if tables else {}
    for i, table in enumerate(tables[1:], start=1):
        for ctrl in sorted(set(first) | set(table)):
            a, b = first.get(ctrl), table.get(ctrl)
            if a is None or b is None:
                row = {"run": i, "controller": ctrl, "metric": None, "first": a is not None, "this": b is not None}
                out.append(row)
                continue
            for key in sorted(set(a) | set(b)):
                if a.get(key) != b.get(key):
                    out.append({"run": i, "controller": ctrl, "metric": key, "first": a.get(key), "this": b.get(key)})
    return out


def plot(record: dict, png: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    walls = record["wall_s"]
    colors = ["tab:green" if r["exit_code"] == 0 else "tab:red" for r in record["results"]]
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.bar(range(1, len(walls) + 1), walls, color=colors)
    ax.set_xticks(range(1, len(walls) + 1))
    ax.set_xlabel("run (green: completed, red: failed or timed out)")
    ax.set_ylabel("wall time (s)")
    load = record["load"]
    clip = f"first {record['seconds_of_clip']} s of the clip" if record["seconds_of_clip"] else "whole clip"
    ax.set_title(
        f"top demo x {record['runs']} ({clip}): {record['completed']} completed, "
        f"metrics identical across them: {record['identical_metrics']}\n"
        f"load: {load['busy_processes']} busy processes"
        + (f" + {load['other_graph']} in another ROS domain" if load["other_graph"] else "")
        + f", {record['cpu_count']} cores",
        fontsize=9,
    )
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--runs", type=int, default=20, help="demos in the series")
    ap.add_argument("--seconds", type=float, help="play only the clip's first SECONDS (default: all of it)")
    ap.add_argument("--busy", type=int, default=2, help="busy-loop processes for the whole series")
    ap.add_argument("--no-other-graph", action="store_true", help="no second graph in another ROS domain")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds one demo may take")
    ap.add_argument("--out", default="docs/figures/demo_stress", help="writes OUT.json and OUT.png")
    ap.add_argument("--work", default="runs/demo_stress", help="parent of the demos' run folders")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "demo-stress", help="top demo again and again under load (busy loops, another graph): does any run hang?"
    )
    add_arguments(p)
    p.set_defaults(func=cmd)


def cmd(args) -> int:
    from top_core.errors import ConfigError

    if args.runs < 1 or args.busy < 0:
        raise ConfigError(f"--runs {args.runs} / --busy {args.busy}: expected runs >= 1 and busy >= 0")
    record = series(args.runs, args.seconds, args.busy, not args.no_other_graph, args.work, args.timeout)
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out + ".json", "w", encoding="utf-8") as f:
        json.dump(record, f, indent=1)
    plot(record, args.out + ".png")
    for d in record["differences"][:20]:
        print(
            f"[demo-stress] run {d['run'] + 1} differs from run 1: {d['controller']} {d['metric']}: "
            f"{d['first']} vs {d['this']}"
        )
    print(
        f"[demo-stress] {record['completed']}/{record['runs']} completed, metrics identical: "
        f"{record['identical_metrics']}; wrote {args.out}.json and .png"
    )
    return 0 if record["completed"] == record["runs"] and record["identical_metrics"] else 1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="top demo-stress", description=__doc__.split("\n\n")[0])
    add_arguments(ap)
    return cmd(ap.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())

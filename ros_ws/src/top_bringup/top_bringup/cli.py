"""The `top` command line."""

from __future__ import annotations

import argparse
import os
import sys
import time

# MuJoCo reads MUJOCO_GL when it is imported: headless offscreen rendering (videos) by default
os.environ.setdefault("MUJOCO_GL", "egl")

VERSION = "0.1.0"


def _parse_overrides(items: list[str]) -> dict[str, dict]:
    """`node.param=value` pairs (value parsed as YAML) -> {node: {param: value}}."""
    import yaml

    from top_core.errors import ConfigError

    out: dict[str, dict] = {}
    for item in items or []:
        if "=" not in item or "." not in item.split("=", 1)[0]:
            raise ConfigError(f"override {item!r} must look like node.param=value")
        key, value = item.split("=", 1)
        node, param = key.split(".", 1)
        out.setdefault(node, {})[param] = yaml.safe_load(value)
    return out


def cmd_launch(args) -> int:
    from top_bringup.graph import load_graph
    from top_bringup.launcher import Launcher

    graph = load_graph(args.graph, _parse_overrides(args.set), controller=args.controller)
    return Launcher(_maybe_viz(graph, args)).run()


def _maybe_viz(graph, args):
    """The graph with the viz node when --viz was given, and the sim's viewer on with --viewer."""
    from top_bringup.graph import with_viewer, with_viz

    if args.viewer:
        graph = with_viewer(graph)
    if not args.viz:
        return graph
    return with_viz(graph, args.viz_port)


def _add_viz_arguments(s) -> None:
    s.add_argument(
        "--viz",
        action="store_true",
        help="also start the viz node: a Foxglove WebSocket server on 127.0.0.1 (robot in 3D, reference "
        "hands, plots of dt, lag, ZML distance and tilt)",
    )
    s.add_argument("--viz-port", type=int, default=8765, help="port of the --viz Foxglove server")
    s.add_argument(
        "--viewer",
        action="store_true",
        help="open MuJoCo's viewer on the simulation (a desktop or xvfb-run display; the physics never waits for it)",
    )


def cmd_demo(args) -> int:
    from top_bringup import demo

    if args.sim_only:
        return _demo_sim_only(args)
    demo.run(args.out, video=args.video, seconds=args.seconds)
    return 0


def _demo_sim_only(args) -> int:
    """The simulator alone on its hold controller: a short smoke test of the stack."""
    from top_bringup.graph import load_graph
    from top_bringup.launcher import Launcher
    from top_bringup.monitor import GraphMonitor

    graph = load_graph("sim_hold", {"sim_bridge": {"mode": "lockstep", "duration": args.duration}})
    launcher = Launcher(graph, quiet_nodes=not args.verbose)
    monitor = GraphMonitor()
    t0 = time.monotonic()
    try:
        code = launcher.run()
    finally:
        time.sleep(0.2)
        summary = monitor.summary()
        monitor.close()
    wall = time.monotonic() - t0
    summary["wall_s"] = round(wall, 2)
    summary["real_time_factor"] = round(summary["sim_time_s"] / wall, 2) if wall > 0 else 0.0
    print("\nTOP demo: simulated G1 on its hold controller (lockstep, headless)")
    for k, v in summary.items():
        print(f"  {k:24s} {v}")
    if code == 0 and summary["fallen"]:
        print("  result: the robot FELL", file=sys.stderr)
        return 1
    return code


def cmd_bench(args) -> int:
    from top_bringup import bench

    if args.levers:
        rows = bench.bench_levers(args.levers, args.levers_only)
        with open(args.levers_markdown, "w", encoding="utf-8") as f:
            f.write(
                f"Realtime levers, one at a time, on the full TOP graph ({args.levers:.0f} s of sim time each; "
                f"`top bench --levers {args.levers:g}`):\n\n" + bench.levers_markdown(rows) + "\n"
            )
        print(bench.levers_markdown(rows))
        return 0
    bench.run(args.out, args.markdown, quick=args.quick)
    return 0


def cmd_teleop(args) -> int:
    """A teleop session: the teleop graph with this source, recorded to a bag."""
    import dataclasses
    import datetime
    import os

    from top_bringup.graph import NodeSpec, load_graph
    from top_bringup.launcher import Launcher

    out = args.record or os.path.join("runs", "teleop", datetime.datetime.now(datetime.UTC).strftime("%Y%m%dT%H%M%S"))
    overrides = {
        "teleop": {"source": args.source},
        "time_optimizer": {"max_lag": args.max_lag},
        "bag_recorder": {"output": os.path.abspath(out)},
    }
    if args.port is not None:
        overrides["teleop"]["udp_port"] = args.port
    if args.source.startswith("file:"):
        overrides["teleop"]["exit_at_end"] = True
    if args.lockstep:
        if not args.source.startswith("file:"):
            from top_core.errors import ConfigError

            raise ConfigError(
                f"--lockstep needs a file source, got --source {args.source!r}: a live operator "
                "moves in wall time, so the sim must run in real time"
            )
        overrides["teleop"]["pace"] = "clock"
        overrides["sim_bridge"] = {"mode": "lockstep"}
        # the run starts on the tick the first reference frame reaches the time optimizer: no node
        # answers a tick before it (no target without z, no hold that depends on discovery timing),
        # and /clock stands at 0 until then, so the operator file cannot run ahead of its reader
        overrides["time_optimizer"]["wait_for_reference"] = True
        overrides["time_optimizer"]["live_sync"] = True
    graph = load_graph("teleop", overrides, controller=args.controller)
    nodes = []
    for n in graph.nodes:
        if n.name == "teleop":
            n = NodeSpec(
                **{**n.__dict__, "terminal": args.source == "keyboard", "ends_graph": args.source.startswith("file:")}
            )
        nodes.append(n)
    graph = _maybe_viz(dataclasses.replace(graph, nodes=tuple(nodes)), args)
    print(
        f"[teleop] source {args.source}, controller {args.controller}, "
        f"{'lockstep sim, frames on /clock' if args.lockstep else 'realtime sim'}, recording to {out}"
    )
    code = Launcher(graph).run()
    return _teleop_summary(out, args.max_lag, code)


def _teleop_summary(bag: str, max_lag: float, code: int) -> int:
    """Print what the session did (final sim state hash included); a session whose reference
    never reached the robot is an error, whatever the graph's exit code."""
    from top_bringup.scripted_teleop import failed_session_summary, session_summary
    from top_policies.model_metadata import write_json

    if not os.path.exists(os.path.join(bag, "metadata.yaml")):
        print(f"[teleop] error: no finished bag at {bag}", file=sys.stderr)
        return code or 1
    try:
        summary, failed = session_summary(bag, max_lag), False
    except ValueError as e:  # no target ever followed the operator: an error, with its record
        summary, failed = failed_session_summary(bag, str(e)), True
    path = os.path.join(bag, "session.json")
    write_json(path, {**summary, "graph_exit_code": code}, indent=1)
    for k, v in summary.items():
        print(f"[teleop] {k:30s} {v}")
    print(f"[teleop] written to {path}")
    if failed:
        print(f"[teleop] error: {summary['error']}", file=sys.stderr)
        return code or 1
    return code


def cmd_teleop_session(args) -> int:
    from top_bringup import scripted_teleop

    pacings = tuple(p.strip() for p in args.pacing.split(","))
    r = scripted_teleop.run(args.out, args.source, args.max_lag, pacings, args.readme)
    # the exit code judges the algorithm (lockstep rows when run); realtime rows also judge this machine
    judged = [x for x in r.values() if x["pacing"] == "lockstep"] or list(r.values())
    return 0 if all(x["stood_throughout"] and x["lag_within_bound"] for x in judged) else 1


def cmd_soak(args) -> int:
    import shlex
    import sys

    from top_bringup import soak

    command = "top " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    period, ctrl = args.control_period, args.controller
    r = soak.run(args.minutes, args.graph, args.out, control_period=period, command=command, controller=ctrl)
    return 0 if r["miss_share"] < 0.01 else 1


def cmd_docs(args) -> int:
    from top_bringup import docs

    print(f"wrote {docs.write(args.out)}")
    return 0


def cmd_graphs(args) -> int:
    from top_bringup.graph import builtin_graphs, graph_summary

    names = builtin_graphs()
    width = max(len(n) for n in names)
    for name in names:
        print(f"{name:{width}s}  {graph_summary(name)}")
    return 0


def cmd_train_lower(args) -> int:
    from top_policies.lower_body.train import main as train_lower

    return train_lower(args.rest)


def _register_optional(sub) -> None:
    """Subcommands owned by the other packages (each package registers its own)."""
    from top_motion.dataset_cli import register as register_dataset

    register_dataset(sub)
    t = sub.add_parser("train", help="train the learned components (needs the training requirements)")
    tsub = t.add_subparsers(dest="train_command", required=True)
    lower = tsub.add_parser(
        "lower", help="PPO lower-body balance policy (see `top train lower -- --help`)", add_help=False
    )
    lower.add_argument("rest", nargs=argparse.REMAINDER)
    lower.set_defaults(func=cmd_train_lower)
    tsub.add_parser("top", help="the time optimization policy (see `top train top --help`)", add_help=False)
    from top_bringup.eval_cli import register as register_eval

    register_eval(sub)
    from top_bringup.report import register as register_report

    register_report(sub)
    from top_bringup.stress import register as register_stress

    register_stress(sub)
    from top_bringup.static_sweep import register as register_static

    register_static(sub)
    from top_bringup.label_cli import register as register_labels

    register_labels(sub)
    try:
        from top_policies.vae.train import register as register_vae
    except ImportError as e:  # torch missing: the runtime set alone still runs the graph
        tsub.add_parser("vae", help=f"unavailable: {e}")
    else:
        register_vae(tsub)


def build_parser() -> argparse.ArgumentParser:
    from top_bringup.controllers import DEFAULT_CONTROLLER

    p = argparse.ArgumentParser(prog="top", description="TOP standing-manipulation stack for the Unitree G1")
    p.add_argument("--version", action="version", version=f"top {VERSION}")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("launch", help="launch a node graph (a YAML file or a built-in graph name)")
    s.add_argument("graph", help="a graph YAML file, or the name of a built-in graph (see `top graphs`)")
    s.add_argument("--set", action="append", metavar="NODE.PARAM=VALUE", help="override a node parameter")
    s.add_argument(
        "--controller",
        default="",
        help="the controller the graph's time optimizer and lower body "
        "run (a top eval controller text; default: the graph's own)",
    )
    _add_viz_arguments(s)
    s.set_defaults(func=cmd_launch)

    s = sub.add_parser("demo", help="the main job: run the graph headless and print a summary")
    s.add_argument("--out", default="runs/demo", help="parent of the run folder")
    # NOTE: off by default: the replay renders in a child process with software Mesa, about 5
    # more minutes for the demo's two runs on 2 cores.
    s.add_argument(
        "--video",
        action="store_true",
        help="also write an offscreen video per run (software rendering in a child process: about 5 more minutes)",
    )
    s.add_argument(
        "--seconds", type=float, help="play only the clip's first SECONDS of source motion (default: all of it)"
    )
    s.add_argument("--sim-only", action="store_true", help="only the simulator on its hold controller")
    s.add_argument("--duration", type=float, default=10.0, help="sim seconds (--sim-only)")
    s.add_argument("--verbose", action="store_true", help="show the nodes' logs (--sim-only)")
    s.set_defaults(func=cmd_demo)

    s = sub.add_parser("bench", help="benchmarks: writes bench.json and docs/bench.md")
    s.add_argument("--out", default="bench.json")
    s.add_argument("--markdown", default="docs/bench.md")
    s.add_argument("--quick", action="store_true", help="fewer, shorter repeats")
    s.add_argument("--levers", type=float, metavar="SECONDS", help="only the realtime levers, SECONDS of sim time each")
    s.add_argument("--levers-markdown", default="docs/bench_levers.md", help="where --levers writes its table")
    s.add_argument("--levers-only", metavar="TEXT", help="only the levers whose label contains TEXT (e.g. '100 Hz')")
    s.set_defaults(func=cmd_bench)

    _register_optional(sub)

    s = sub.add_parser(
        "teleop",
        help="a teleoperation session, recorded to a bag",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    s.add_argument("--source", default="udp", help="file:PATH | udp | keyboard")
    s.add_argument(
        "--controller",
        default=DEFAULT_CONTROLLER,
        help="what re-times and balances, as in top eval: top | fixed:<dt> | speed_limit:<V> | "
        "zmp_preview[:<m>] | stiff_stance+<fixed:..|speed_limit:..|top> | no_chunk | no_prior; "
        "the default is the best of the committed results",
    )
    s.add_argument("--max-lag", type=float, default=1.0, help="bound on the lag behind the operator (s)")
    s.add_argument(
        "--port", type=int, default=None, help="UDP port of --source udp (None: the teleop node's udp_port, 9870)"
    )
    s.add_argument("--record", default="", help="bag folder, new or empty ('': runs/teleop/<UTC time>)")
    s.add_argument(
        "--lockstep",
        action="store_true",
        help="file sources: lockstep sim, operator frames paced by /clock (results independent of CPU load)",
    )
    _add_viz_arguments(s)
    s.set_defaults(func=cmd_teleop)

    s = sub.add_parser("teleop-session", help="the scripted session: fast_wave through TOP and fixed dt 0.01, compared")
    s.add_argument("--source", default="file:bags/teleop/fast_wave.npz")
    s.add_argument("--max-lag", type=float, default=1.0)
    s.add_argument("--out", default="docs/results/teleop")
    s.add_argument(
        "--readme",
        default="docs/teleoperation.md",
        help="markdown file whose generated teleop table is rewritten ('' for none)",
    )
    s.add_argument(
        "--pacing",
        default="lockstep,realtime",
        help="comma-separated: lockstep (sim waits, operator on /clock), realtime (wall clock)",
    )
    s.set_defaults(func=cmd_teleop_session)

    s = sub.add_parser("soak", help="long realtime run: missed deadlines and memory (writes docs/soak.md)")
    s.add_argument("--minutes", type=float, default=10.0)
    s.add_argument("--graph", default="pipeline")
    s.add_argument("--control-period", type=float, default=0.02, help="0.01: the graph at 100 Hz")
    s.add_argument("--controller", default="", help="the controller of the graph (default: the graph file's)")
    s.add_argument("--out", default="docs/soak.md")
    s.set_defaults(func=cmd_soak)

    s = sub.add_parser("docs", help="regenerate docs/parameters.md from the node parameter schemas")
    s.add_argument("--out", default="docs/parameters.md")
    s.set_defaults(func=cmd_docs)

    s = sub.add_parser("graphs", help="list the built-in graphs")
    s.set_defaults(func=cmd_graphs)
    return p


def main(argv=None) -> int:
    from top_core.errors import TopError

    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:2] == ["train", "lower"]:
        # argparse cannot hand a subcommand's options through REMAINDER; the trainer parses them.
        from top_policies.lower_body.train import main as train_lower

        return int(train_lower(argv[2:]) or 0)
    if argv[:2] == ["train", "top"]:
        from top_policies.top_policy.train import main as train_top

        return int(train_top(argv[2:]) or 0)
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except TopError as e:
        print(f"top: error: {e}", file=sys.stderr)
        return 2
    except FileNotFoundError as e:
        print(f"top: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

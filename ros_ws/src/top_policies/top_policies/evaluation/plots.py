"""Figures of the evaluation (matplotlib, Agg): the Pareto plot of time cost against success and
E_g, the per-clip time series (the paper's evaluation figure) and the k sensitivity curves."""

from __future__ import annotations

import numpy as np

from top_policies.evaluation.metrics import EpisodeLog

MARKERS = {"M": "o", "T": "s"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def pareto(results_by_set: dict[str, dict[str, dict]], png: str) -> str:
    """Time cost (x) against success rate and E_g, one point per controller and set."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    names = sorted({n for res in results_by_set.values() for n in res})
    colors = {n: plt.cm.tab10(i % 10) for i, n in enumerate(names)}
    for set_name, res in results_by_set.items():
        for name, agg in res.items():
            for ax, key in zip(axes, ("success", "e_g"), strict=True):
                ax.scatter(
                    agg["time_cost"],
                    agg[key],
                    marker=MARKERS.get(set_name, "^"),
                    color=colors[name],
                    s=46,
                    label=f"{name} ({set_name})",
                )
                ax.annotate(name, (agg["time_cost"], agg[key]), fontsize=7, xytext=(3, 3), textcoords="offset points")
    axes[0].set_ylabel("success rate (%)")
    axes[1].set_ylabel("E_g (mean |projected gravity xy|)")
    for ax in axes:
        ax.set_xlabel("time cost (s per 15 s of source)")
        ax.grid(alpha=0.3)
    axes[0].set_title("faster is left, safer is up")
    axes[1].set_title("faster is left, more upright is down")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 7), fontsize=7)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return png


def pareto_front(points: dict[str, tuple[float, float]]) -> list[str]:
    """Names of the non-dominated points of {name: (time cost, success)}, fastest first."""
    front = [
        n
        for n, (t, s) in points.items()
        if not any((t2 <= t and s2 >= s) and (t2 < t or s2 > s) for m, (t2, s2) in points.items() if m != n)
    ]
    return sorted(front, key=lambda n: points[n][0])


def _family(name: str) -> str:
    for prefix in ("stiff_stance+", "speed_limit", "zmp_preview", "fixed:", "oracle", "top"):
        if name.startswith(prefix):
            return prefix
    return name


def pareto_set(results: dict[str, dict], set_name: str, png: str) -> str:
    """One set: success rate (y) against time cost (x) of every row; the non-dominated front is
    drawn in grey, TOP in red."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8.5, 5.2))
    pts = {n: (a["time_cost"], a["success"]) for n, a in results.items() if n != "fixed_root"}
    families = sorted({_family(n) for n in pts})
    colors = {f: plt.cm.tab10(i % 10) for i, f in enumerate(families)}
    front = pareto_front({n: p for n, p in pts.items() if not n.startswith("oracle")})  # controllers only
    ax.plot(
        [pts[n][0] for n in front],
        [pts[n][1] for n in front],
        color="0.75",
        lw=2.5,
        zorder=1,
        label="non-dominated front of the controllers (the oracle sees the outcome)",
    )
    for name, (t, s) in pts.items():
        is_top = name == "top"
        ax.scatter(
            t,
            s,
            color="red" if is_top else colors[_family(name)],
            s=90 if is_top else 40,
            marker="*" if is_top else "o",
            zorder=3,
        )
        ax.annotate(name, (t, s), fontsize=7, xytext=(4, -3 if is_top else 3), textcoords="offset points")
    ax.set_xlabel("time cost (s per 15 s of source)")
    ax.set_ylabel("success rate (%)")
    ax.set_title(f"set {set_name}: up and left is better (TOP: red star)")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return png


def timeseries(logs: dict[str, EpisodeLog], upper_idx: np.ndarray, png: str, title: str = "") -> str:
    """Per-tick upper-body joint error, tilt (|projected gravity xy|) and applied dt of one clip."""
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
    for name, lg in logs.items():
        t = np.asarray(lg.t)
        if t.size == 0:
            continue
        q = np.asarray(lg.q)[:, upper_idx]
        err = np.mean(np.abs(q - np.asarray(lg.target_upper)), axis=1)
        tilt = np.linalg.norm(np.asarray(lg.gravity_xy), axis=1)
        label = name + (f" (fell at {lg.fell_at:.1f} s)" if lg.fell_at is not None else "")
        (line,) = axes[0].plot(t, err, lw=1, label=label)
        axes[1].plot(t, tilt, lw=1, color=line.get_color())
        axes[2].plot(t, lg.applied_dt, lw=1, color=line.get_color())
        if lg.fell_at is not None:
            for ax in axes:
                ax.axvline(lg.fell_at, color=line.get_color(), ls=":", lw=1)
    axes[0].set_ylabel("E_jpe upper (rad)")
    axes[1].set_ylabel("|g_xy|")
    axes[2].set_ylabel("applied dt (s)")
    axes[2].set_xlabel("execution time (s)")
    axes[2].set_ylim(0.0, 0.105)
    axes[0].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    if title:
        axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return png


def k_sensitivity(
    results: dict[str, dict],
    ks: tuple[float, ...],
    orders: tuple[str, ...],
    png: str,
    title: str = "",
    base: str = "top",
) -> str:
    """Success and time cost against k, one curve per weight ordering (``<base>:k=<k>:<order>`` rows)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for order in orders:
        rows = [results.get(f"{base}:k={k}:{order}") for k in ks]
        xs = [k for k, r in zip(ks, rows, strict=True) if r]
        for ax, key in zip(axes, ("success", "time_cost"), strict=True):
            ax.plot(xs, [r[key] for r in rows if r], marker="o", label=order)
    axes[0].set_ylabel("success rate (%)")
    axes[1].set_ylabel("time cost (s per 15 s)")
    for ax in axes:
        ax.set_xlabel("k (chunk weights exp(-k i))")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return png

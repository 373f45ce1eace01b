"""The dt sources of the time optimizer's modes: the learned TOP policy (ONNX) or a baseline
re-timer, wired into :class:`top_core.retiming.TimeOptimizerCore` by the node and the fast
evaluator alike."""

from __future__ import annotations

from top_core.retiming import POLICY_MODES, RETIMER_MODES, make_retimer


def make_dt_source(
    mode: str,
    robot,
    control_period: float,
    horizon: int,
    *,
    model_dir: str = "",
    speed_limit: float = 1.0,
    lookahead: float = 0.3,
    zmp_margin: float = 0.02,
):
    """(dt source, TOP runtime) of a time-optimizer ``mode``, as the node and the fast evaluator
    run it: the ONNX TOP policy (its runtime returned too, for resets), a baseline re-timer, or
    (None, None) for a fixed dt."""
    if mode in POLICY_MODES:
        from top_policies.top_policy.runtime import TopPolicyRuntime

        runtime = TopPolicyRuntime(model_dir, robot, control_period, horizon=horizon)
        return runtime.predict, runtime
    if mode in RETIMER_MODES:
        return make_retimer(
            mode,
            robot,
            horizon=horizon,
            control_period=control_period,
            speed_limit=speed_limit,
            lookahead=lookahead,
            zmp_margin=zmp_margin,
        ).predict, None
    return None, None

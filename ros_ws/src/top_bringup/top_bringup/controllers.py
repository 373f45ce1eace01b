"""One home for "which controller runs": the default a user gets (`top demo`, `top teleop`, the
built-in graphs) and the node parameters that make a graph run a given controller.

Controller texts are the evaluation's (:class:`top_policies.evaluation.runner.ControllerSpec`):
``top``, ``fixed:<dt>``, ``speed_limit:<V>``, ``zmp_preview[:<m>]``, ``stiff_stance+<...>``, ...
"""

from __future__ import annotations

from top_core.errors import ConfigError

# The best controller of the committed results on the nominal model (docs/results.md), by the
# rule of :func:`best_controller` (a test holds this constant to it): the most clips of T standing
# among the controllers that play M within 10 % of its original duration; among those, time
# costs on T within 1 % of the fastest are a tie, won by the lower tilt (E_g) on T. Today that is
# the learned residual over the stiff stance (models/lower_body_residual) with the joint speed
# limit at 2.0 rad/s (T: 100 % in 30.0 s per 15 s of source, E_g 0.0143; M: 100 % in 15.0 s).
# The w/o-prior ablation on the residual (residual+no_prior) plays T 0.14 s faster (0.5 %) and
# tilts 44 % more (E_g 0.0206), the kind of difference the tie band is for; TOP on the residual
# (residual+top) plays as its initial guess does, 0.4 s slower. Trained on the nominal model,
# the residual needs the model to be right: under an unmodelled payload see the payload study,
# where TOP on the soft-gain lower body (--controller top) was the most robust.
DEFAULT_CONTROLLER = "residual+speed_limit:2.0"


# the rule's bounds: M played within this share of its original duration, and time costs on T
# within this share of the fastest counted as equal
M_TIME_SLACK, T_TIME_TIE = 0.10, 0.01


def best_controller(results_t: dict, results_m: dict) -> str:
    """The default's rule over the report's results ({row: aggregate} of set T and set M): the
    most clips of T standing among the rows that play M within M_TIME_SLACK of its original
    duration (Fixed Root, whose base is pinned, and the oracle, which sees the outcome, are no
    controllers); time costs on T within T_TIME_TIE of the fastest of those tie, and the lower
    E_g on T wins."""
    from top_bringup.baselines import ORACLE
    from top_policies.evaluation.metrics import SOURCE_REFERENCE_DURATION  # time costs are per this

    rows = [
        t
        for t, a in results_t.items()
        if t in results_m
        and t not in ("fixed_root", ORACLE)
        and results_m[t]["time_cost"] <= SOURCE_REFERENCE_DURATION * (1.0 + M_TIME_SLACK)
    ]
    if not rows:
        raise ValueError("no row plays M within the rule's time bound: no default to pick")
    most = max(results_t[t]["success"] for t in rows)
    rows = [t for t in rows if results_t[t]["success"] == most]
    fastest = min(results_t[t]["time_cost"] for t in rows)
    tied = [t for t in rows if results_t[t]["time_cost"] <= fastest * (1.0 + T_TIME_TIE)]
    return min(tied, key=lambda t: results_t[t]["e_g"])


def parse(text: str, root: str | None = None):
    """The spec of a controller text, with the model folders of ``root`` (default: the checkout,
    as the launcher's nodes see it)."""
    from top_bringup.launcher import repo_root
    from top_policies.evaluation.runner import ControllerSpec, default_dirs

    return ControllerSpec.parse(text, **default_dirs(root if root is not None else repo_root()))


def _policy_uses_latent(lower_dir: str) -> bool:
    """Whether the lower-body policy in ``lower_dir`` takes the latent (its verified policy.json)."""
    from top_policies.model_metadata import load_policy_metadata

    return bool(load_policy_metadata(lower_dir, {"kind": "lower_body_policy"})["use_latent"])


def _top_uses_latent(top_dir: str) -> bool:
    """Whether the TOP policy in ``top_dir`` takes the latent (its verified policy.json)."""
    from top_policies.model_metadata import load_policy_metadata

    return int(load_policy_metadata(top_dir, {"kind": "top_policy"})["latent_dim"]) > 0


def node_parameters(spec) -> dict[str, dict]:
    """Parameters of the time optimizer and the lower-body node that run ``spec`` in a graph.
    The time optimizer reads /reference/clip (with z) when the lower-body policy or TOP takes z,
    and the motion encoder then runs the controller's encoder (TOP's own, see ControllerSpec)."""
    if spec.lean and not spec.uses_lower_policy:
        raise ConfigError(
            f"controller {spec.name!r}: the stance lean runs in the graph under the residual policy only "
            "(residual+lean+<...>); the stiff stance's node answers without the IMU it leans by. "
            "Run it in fast mode (drop --graph)"
        )
    latent = spec.uses_latent and (
        (spec.uses_lower_policy and _policy_uses_latent(spec.lower_dir))
        or (spec.uses_top_policy and _top_uses_latent(spec.top_dir))
    )
    out = {
        "time_optimizer": {
            "mode": spec.time_optimizer_mode,
            "fixed_dt": spec.fixed_dt,
            "use_latent": latent,
            "model_dir": spec.top_dir,
            "k": spec.k,
            "weight_order": spec.weight_order,
            "horizon": spec.horizon,
            "speed_limit": spec.speed_limit,
            "lookahead": spec.lookahead,
            "zmp_margin": spec.zmp_margin,
        },
        "lower_body_policy": {"model_dir": spec.lower_dir, "controller": spec.lower, "stance_lean": spec.lean},
    }
    if latent:
        out["motion_encoder"] = {"model_dir": spec.encoder_dir}
    return out

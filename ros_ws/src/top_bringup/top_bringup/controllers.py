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
# costs on T within 1 % of the fastest are a tie, won by the most clips of M standing with 3 kg
# at each hand (the payload study: a load no policy is told of, what a manipulation stack meets
# first), then by the lower tilt (E_g) on T. The payload step was added after the stance lean's
# numbers were in: the residual over the stiff stance with the joint speed limit at 2.0 rad/s
# stands T 100 % in 30.0 s per 15 s of source and M 100 % in 15.0 s with the lean under it and
# without it (the same re-timer, the same dt), and leaning tilts it more (E_g on T 0.0211 against
# 0.0143: the lean is a tilt), but with 3 kg a hand only the lean holds set M's reach and handover
# clips. Rows measured under no payload lose such ties.
DEFAULT_CONTROLLER = "residual+lean+speed_limit:2.0"


# the rule's bounds: M played within this share of its original duration, and time costs on T
# within this share of the fastest counted as equal
M_TIME_SLACK, T_TIME_TIE = 0.10, 0.01


def best_controller(results_t: dict, results_m: dict, loaded_m: dict | None = None) -> str:
    """The default's rule over the report's results ({row: aggregate} of set T and set M, and
    ``loaded_m`` of set M with 3 kg a hand): the most clips of T standing among the rows that play
    M within M_TIME_SLACK of its original duration (Fixed Root, whose base is pinned, and the
    oracle, which sees the outcome, are no controllers); time costs on T within T_TIME_TIE of the
    fastest of those tie, won by the most success in ``loaded_m`` (a row it lacks ranks last),
    then by the lower E_g on T."""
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
    loaded = loaded_m or {}

    def rank(t: str) -> tuple:
        held = loaded[t]["success"] if t in loaded else None
        return (held is None, -(held or 0.0), results_t[t]["e_g"])

    return min(tied, key=rank)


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

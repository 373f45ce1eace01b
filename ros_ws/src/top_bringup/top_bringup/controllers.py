"""One home for "which controller runs": the default a user gets (`top demo`, `top teleop`, the
built-in graphs) and the node parameters that make a graph run a given controller.

Controller texts are the evaluation's (:class:`top_policies.evaluation.runner.ControllerSpec`):
``top``, ``fixed:<dt>``, ``speed_limit:<V>``, ``zmp_preview[:<m>]``, ``stiff_stance+<...>``, ...
"""

from __future__ import annotations

# The best controller of the committed results on the nominal model (docs/results.md), by this
# rule: the most clips of T standing among the controllers that play M within 10 % of its
# original duration, then the lower time cost on T. Today that is the learned residual over the
# stiff stance (models/lower_body_residual) with the joint speed limit at 2.0 rad/s (T: 100 % in
# 30.0 s per 15 s of source; M: 100 % in 15.0 s); the no-learning stiff stance with the speed
# limit at 1.0 stands 96.4 % of T in 57.8 s, TOP on the residual (residual+top) plays as its
# initial guess does. Trained on the nominal model, the residual needs the model to be right:
# under an unmodelled payload see the payload study, where TOP on the soft-gain lower body
# (--controller top) was the most robust.
DEFAULT_CONTROLLER = "residual+speed_limit:2.0"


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
        "lower_body_policy": {"model_dir": spec.lower_dir, "controller": spec.lower},
    }
    if latent:
        out["motion_encoder"] = {"model_dir": spec.encoder_dir}
    return out

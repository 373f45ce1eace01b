"""One home for "which controller runs": the default a user gets (`top demo`, `top teleop`, the
built-in graphs) and the node parameters that make a graph run a given controller.

Controller texts are the evaluation's (:class:`top_policies.evaluation.runner.ControllerSpec`):
``top``, ``fixed:<dt>``, ``speed_limit:<V>``, ``zmp_preview[:<m>]``, ``stiff_stance+<...>``, ...
"""

from __future__ import annotations

# The best controller of the committed results on the nominal model (docs/results.md), by this
# rule: the most clips of T standing among the controllers that play M within 10 % of its
# original duration, then the lower time cost on T. Today that is the no-learning stack: the legs
# held stiff at the stance and the joint speed limit at 1.0 rad/s (T: 96.4 % in 57.8 s per 15 s
# of source; M: 100 % in 16.3 s). It needs the model to be right: with an unmodelled 0.5 kg in
# each hand it stands on 18.8 % of T where TOP on the learned lower body stands on 62.5 % (the
# payload study), so --controller top is the choice for a robot whose masses are uncertain.
DEFAULT_CONTROLLER = "stiff_stance+speed_limit:1.0"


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

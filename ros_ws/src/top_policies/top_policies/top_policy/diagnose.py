"""How often episodes fall in the TOP training env when every tick plays one constant dt: what
slowing can buy in the env a TOP recipe trains in (docs/top_recipes.md).

    python -m top_policies.top_policy.diagnose --dataset cache/datasets/T_train --dt 0.01,0.05 \\
        --set env.lower.random_start=0.0 --set env.lower.episode_length=80

``--set KEY=VALUE`` overlays TopTrainConfig keys (dotted paths, YAML values; unknown keys are
refused); ``--config`` a YAML file of overrides, as for `top train top`.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, replace

import numpy as np
import yaml


@dataclass(frozen=True)
class FallRate:
    dt: float
    falls: int
    episodes: int  # episodes that ended (falls and time outs)
    ticks: int
    applied_dt: float  # mean dt the env applied (the constant, once the first chunk is blended in)

    @property
    def rate(self) -> float:
        return self.falls / self.episodes if self.episodes else float("nan")


def constant_dt_fall_rates(env_cfg, motions, lower_policy, dts, ticks: int | None = None) -> list[FallRate]:
    """One fresh TopEnv per dt (same seed), stepped ``ticks`` times (default: one episode length)
    with every chunk entry at that dt."""
    from top_policies.top_policy.env import TopEnv, dt_to_action

    # a constant dt is an absolute action: without a guide, whose chunk would turn it into a
    # residual (dt = guess x 10^a) and play the guess's timing scaled instead
    env_cfg = replace(env_cfg, guide="original")
    out = []
    for dt in dts:
        env = TopEnv(env_cfg, motions, lower_policy)
        action = np.full((env.num_envs, env.horizon), float(dt_to_action(np.array([dt]))[0]))
        n = ticks or env.max_ticks
        applied = [env.step(action)[4]["dt"].mean() for _ in range(n)]
        out.append(FallRate(float(dt), env.fall_episodes, env.episodes, n, float(np.mean(applied[1:] or applied))))
    return out


def _set(base: dict, assignment: str) -> None:
    from top_core.errors import ConfigError

    key, sep, value = assignment.partition("=")
    if not sep or not key:
        raise ConfigError(f"--set {assignment!r}: expected KEY=VALUE, e.g. env.lower.random_start=0.0")
    node = base
    parts = key.split(".")
    for p in parts[:-1]:
        if not isinstance(node.get(p), dict):
            raise ConfigError(f"--set {assignment!r}: {p!r} is not a section of the TOP training config")
        node = node[p]
    node[parts[-1]] = yaml.safe_load(value)


def main(argv=None) -> int:
    from top_core.config import from_dict
    from top_core.robots import get_robot
    from top_policies.lower_body.train import base_config, load_motions
    from top_policies.top_policy.config import TopTrainConfig
    from top_policies.top_policy.train import STIFF_STANCE, lower_policy_fn, stiff_stance_policy, with_lower_policy

    ap = argparse.ArgumentParser(prog="python -m top_policies.top_policy.diagnose", description=__doc__.split("\n")[0])
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--dt", default="0.01,0.03,0.05", help="comma-separated constant dt values (s)")
    ap.add_argument("--lower", default="models/lower_body", help=f"lower-body policy folder, or {STIFF_STANCE!r}")
    ap.add_argument("--config", help="YAML overrides of the TOP training config")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--ticks", type=int, help="control ticks per dt (default: one episode length)")
    args = ap.parse_args(argv)
    base = base_config(TopTrainConfig(), "", False, args.config)
    for a in args.set:
        _set(base, a)
    cfg = from_dict(TopTrainConfig, base)
    robot = get_robot(cfg.env.lower.robot)
    if args.lower == STIFF_STANCE:
        policy, meta = stiff_stance_policy(cfg)
    else:
        policy, meta = lower_policy_fn(args.lower, robot, cfg.env.lower.control_period)
    cfg = with_lower_policy(cfg, meta)
    lower = replace(cfg.env.lower, use_latent=bool(meta["use_latent"]))  # z exactly when the policy takes it
    env_cfg = replace(cfg.env, lower=lower)
    motions = load_motions(args.dataset, cfg.encoder, lower.use_latent)
    print(
        f"[diagnose] {args.dataset}, {lower.num_envs} envs, random_start {lower.random_start}, episode "
        f"{lower.episode_length} s, randomisation {'on' if lower.randomization.enabled else 'off'}",
        flush=True,
    )
    for dt in [float(x) for x in args.dt.split(",")]:
        t0 = time.time()
        (r,) = constant_dt_fall_rates(env_cfg, motions, policy, [dt], args.ticks)
        print(
            f"[diagnose] dt {r.dt:.3f}: {r.falls}/{r.episodes} episodes fell ({100 * r.rate:.0f} %) in {r.ticks} "
            f"ticks ({time.time() - t0:.0f} s)",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Re-timing of a reference motion, the pure core of the time optimizer (no ROS, no learning):

- :mod:`.playhead`: source-time playhead, linear interpolation, dt-chunk blending, the reference
  buffer, and the stack's timing constants (FRAME_PERIOD, DT_MIN, DT_MAX);
- :mod:`.catchup`: how a live clip catches up with its operator when the lag grows;
- :mod:`.retimers`: the baseline re-timers (joint speed limit, ZMP preview);
- :mod:`.optimizer`: TimeOptimizerCore, which buffers clips and re-times them each control tick
  with any dt source (the learned policy is wired in by ``top_policies.time_optimizer``).
"""

from top_core.retiming.catchup import CatchUp, CatchUpConfig, catchup_dt, lag_growth, reference_speed  # noqa: I001
from top_core.retiming.optimizer import MODES, POLICY_MODES, ClipFrames, TimeOptimizerCore, policy_decimation
from top_core.retiming.playhead import (
    DT_MAX,
    DT_MIN,
    FRAME_PERIOD,
    WEIGHT_ORDERS,
    ChunkBlender,
    Playhead,
    ReferenceBuffer,
    Target,
    chunk_weights,
    clamp_dt,
)
from top_core.retiming.retimers import RETIMER_MODES, make_retimer

__all__ = [
    "policy_decimation",
    "DT_MAX",
    "DT_MIN",
    "FRAME_PERIOD",
    "MODES",
    "POLICY_MODES",
    "RETIMER_MODES",
    "WEIGHT_ORDERS",
    "CatchUp",
    "CatchUpConfig",
    "ChunkBlender",
    "ClipFrames",
    "Playhead",
    "ReferenceBuffer",
    "Target",
    "TimeOptimizerCore",
    "catchup_dt",
    "chunk_weights",
    "clamp_dt",
    "lag_growth",
    "make_retimer",
    "reference_speed",
]

"""What a motion bag holds: its topics, message types, clock and dataset summary (no rclpy).

A motion bag is a rosbag2 folder (version 9, MCAP storage, zstd chunk compression):

- ``/reference/motion`` (``top_msgs/msg/MotionFrame``): every frame of every clip, clips back
  to back, 0.01 s apart on the bag clock (which starts at ``BAG_EPOCH_NS``, fixed so that a
  regenerated bag is byte-identical). Header stamps equal the bag timestamps.
- ``/reference/clip_info`` (``std_msgs/msg/String``): one JSON object per clip, written at the
  timestamp of the clip's first frame: its metadata (category, duration, peak joint speed,
  amplitude, ...) plus ``frames`` and ``crc32`` of the clip's serialized frames.
- ``metadata.yaml`` ``custom_data["top_motion"]``: JSON summary of the dataset (set, split,
  seed, clip count, joint names, generator version).
"""

from __future__ import annotations

from pathlib import Path

MOTION_TOPIC = "/reference/motion"
CLIP_INFO_TOPIC = "/reference/clip_info"
MOTION_TYPE = "top_msgs/msg/MotionFrame"
STRING_TYPE = "std_msgs/msg/String"
BAG_EPOCH_NS = 1_700_000_000 * 1_000_000_000
FRAME_ID = "pelvis"
CUSTOM_KEY = "top_motion"


def bag_size(path: str | Path) -> int:
    """Bytes of every file in the bag folder."""
    return sum(f.stat().st_size for f in Path(path).rglob("*") if f.is_file())

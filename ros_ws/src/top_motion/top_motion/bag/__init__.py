"""rosbag2 (MCAP) motion bags: write clips, read frames, load clips for training. No rclpy.

- :mod:`~top_motion.bag.layout`: what a motion bag holds (topics, types, bag clock, dataset summary).
- :mod:`~top_motion.bag.typestore`: message definitions from the ``.msg`` files, which travel in the bag.
- :mod:`~top_motion.bag.writer`: :class:`AtomicBagWriter` (built in a hidden folder, renamed on
  success) and :func:`write_clips`.
- :mod:`~top_motion.bag.reader`: :class:`MotionBag` (validated frames), :func:`load_clips`, :func:`bag_info`.
- :mod:`~top_motion.bag.cdr`: the fast MotionFrame decoder the reader uses.
- :mod:`~top_motion.bag.tf`: /tf and /robot_description of a recorded robot, for 3D viewers (imported
  on its own: it builds the robot model).
"""

from top_motion.bag.layout import (
    BAG_EPOCH_NS,
    CLIP_INFO_TOPIC,
    CUSTOM_KEY,
    FRAME_ID,
    MOTION_TOPIC,
    MOTION_TYPE,
    STRING_TYPE,
    bag_size,
)
from top_motion.bag.reader import Frame, MotionBag, bag_info, check_joint_names, load_clips
from top_motion.bag.typestore import ensure_type, find_msg_file, msg_search_dirs, typestore
from top_motion.bag.writer import AtomicBagWriter, BagSummary, frame_message, write_clips

__all__ = [
    "BAG_EPOCH_NS",
    "CLIP_INFO_TOPIC",
    "CUSTOM_KEY",
    "FRAME_ID",
    "MOTION_TOPIC",
    "MOTION_TYPE",
    "STRING_TYPE",
    "AtomicBagWriter",
    "BagSummary",
    "Frame",
    "MotionBag",
    "bag_info",
    "bag_size",
    "check_joint_names",
    "ensure_type",
    "find_msg_file",
    "frame_message",
    "load_clips",
    "msg_search_dirs",
    "typestore",
    "write_clips",
]

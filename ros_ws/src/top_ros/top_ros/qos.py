"""QoS profiles of the graph, in one place."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Control-loop streams: reliable so that lockstep never loses the command that answers a state.
CONTROL = QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
# The same streams as their publishers offer them: a writer keeps this many samples to re-send to
# a reliable reader that has not acknowledged them, so an observer starved of CPU for a while
# (an evaluation collector on a loaded machine, where a lockstep graph runs 20 ticks in 50 ms)
# is sent every sample late instead of losing the oldest; the controllers' own readers keep 20.
CONTROL_OUT = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
# Reference streams (motion frames, clips): reliable, deep, the consumer buffers. Transient local:
# a reader that matches late (the time optimizer behind a live encoder that started streaming
# to its first reader) still gets the newest 500 frames (5 s at 100 Hz), from frame 0 on.
REFERENCE = QoSProfile(
    depth=500,
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
# Status: latched so that a late joiner (the launcher) sees the newest one.
STATUS = QoSProfile(
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
)
# Observers that must see every sample of a fast lockstep run (evaluation collectors): the reader
# keeps all, so a Python callback that falls behind delays samples but never loses one (and the
# writers' CONTROL_OUT history re-sends what the reader's process was too starved to receive).
OBSERVE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_ALL)
CLOCK = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)

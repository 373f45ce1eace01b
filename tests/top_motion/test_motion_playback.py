"""Playback schedule: the lead, no bursts, end of bag, loops, start offset, clock jumps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from top_core.errors import ConfigError
from top_motion.bag import Frame
from top_motion.playback import Playback, PlaybackConfig

T0 = 5_000_000_000
N = 300  # 3 s of frames


def frames_from(start_ns: int):
    for i in range(N):
        t = T0 + i * 10_000_000
        if t >= start_ns:
            yield Frame(
                t,
                "X/test/0",
                i,
                i * 0.01,
                False,
                i == N - 1,
                ("j",),
                np.zeros(1),
                np.zeros(1),
                np.zeros(6),
                np.zeros(3),
            )


def make(**kw) -> Playback:
    return Playback(frames_from, T0, PlaybackConfig(**kw))


def drain(pb: Playback) -> list:
    out = []
    while True:
        batch = pb.due()
        if not batch:
            return out
        out += batch


def test_frames_come_lead_time_ahead_and_in_order():
    pb = make(rate=1.0, lead_time=0.5, max_burst=10_000)
    first = drain(pb)
    assert [f.frame_index for _, f in first] == list(range(51))  # 0 .. 0.50 s
    pb.advance(0.25)
    more = drain(pb)
    assert [f.frame_index for _, f in more] == list(range(51, 76))
    assert all(t <= pb.playhead + 0.5 + 1e-9 for t, _ in first + more)


def test_rate_scales_the_playhead_and_the_lead():
    pb = make(rate=2.0, lead_time=0.5, max_burst=10_000)
    assert len(drain(pb)) == 101  # lead of 1.0 s of source
    pb.advance(0.5)  # 1.0 s of source
    assert pb.playhead == pytest.approx(1.0)
    assert len(drain(pb)) == 100


def test_never_all_at_once():
    pb = make(lead_time=60.0, max_burst=50)
    assert len(pb.due()) == 50
    assert len(pb.due()) == 50


def test_end_of_bag_only_after_the_playhead_passes_the_last_frame():
    pb = make(lead_time=2.0, max_burst=10_000)
    drain(pb)
    pb.advance(1.5)
    got = drain(pb)
    assert got[-1][1].last_frame and pb.exhausted
    assert not pb.finished  # all published, but the last frame plays at 2.99 s
    pb.advance(1.49)
    assert pb.finished and pb.published == N


def test_loop_continues_the_timeline():
    pb = make(lead_time=0.0, loop=True, max_burst=10_000)
    out = drain(pb)
    for _ in range(700):
        pb.advance(0.01)
        out += drain(pb)
    idx = [f.frame_index for _, f in out]
    assert idx[:N] == list(range(N)) and idx[N : 2 * N] == list(range(N))
    times = [t for t, _ in out]
    assert np.all(np.diff(times) > 0) and pb.loops == 2 and not pb.finished


def test_start_offset_skips_the_beginning():
    pb = make(start_offset=1.0, lead_time=0.0)
    ((t, f),) = pb.due()
    assert f.frame_index == 100 and t == pytest.approx(0.0)


def test_clock_going_back_or_nan_does_not_move_the_playhead():
    pb = make()
    pb.advance(1.0)
    pb.advance(-5.0)
    pb.advance(math.nan)
    assert pb.playhead == pytest.approx(1.0)


def test_bad_config():
    for bad in ({"rate": 0.0}, {"rate": math.nan}, {"lead_time": -1.0}, {"max_burst": 0}, {"start_offset": math.inf}):
        with pytest.raises(ConfigError):
            PlaybackConfig(**bad)

"""The motion_encoder's window assembler: the same windows as training, in frame order."""

import numpy as np
import pytest

from top_core.errors import InvalidInputError
from top_policies.vae.features import clip_windows
from top_policies.vae.stream import StreamFrame, WindowAssembler

W, CP, DT = 3, 0.02, 0.01


def frames(n: int, sid: str = "M/a/0", dim: int = 4, offset: float = 0.0) -> list[StreamFrame]:
    feats = np.arange(n * dim, dtype=float).reshape(n, dim) + offset
    return [StreamFrame(sid, i, round(i * DT, 9), i == n - 1, feats[i]) for i in range(n)]


def feed(asm: WindowAssembler, fs) -> list:
    out = []
    for f in fs:
        out += asm.push(f)
    return out


@pytest.mark.parametrize("n", [1, 5, 40, 400])
def test_offline_windows_equal_the_training_windows(n):
    fs = frames(n)
    out = feed(WindowAssembler(W, CP), fs)
    assert [r.frame.frame_index for r in out] == list(range(n))
    expected = clip_windows(np.stack([f.features for f in fs]), W, 2)
    np.testing.assert_array_equal(np.stack([r.window for r in out]), expected)
    assert not any(r.future_padded for r in out)


def test_a_frame_waits_for_its_future_half_window():
    asm = WindowAssembler(W, CP)
    fs = frames(20)
    ready_after = {}
    for f in fs:
        for r in asm.push(f):
            ready_after[r.frame.frame_index] = f.frame_index
    # frame i needs frame i + 2W (W control periods of 0.02 s at 0.01 s per frame); the rest wait for last_frame
    assert all(ready_after[i] == i + 2 * W for i in range(20 - 2 * W))
    assert all(ready_after[i] == 19 for i in range(20 - 2 * W, 20))


def test_a_new_clip_flushes_the_previous_one_in_order():
    asm = WindowAssembler(W, CP)
    a = frames(10, "M/a/0")[:-1]  # cut short: no last_frame
    b = frames(10, "M/b/1", offset=1000.0)
    out = feed(asm, a + b)
    assert [(r.frame.source_id, r.frame.frame_index) for r in out] == [("M/a/0", i) for i in range(9)] + [
        ("M/b/1", i) for i in range(10)
    ]
    assert asm.clips_cut == 1 and asm.clips_started == 2
    assert out[12].window.min() >= 1000.0  # no frame of clip a leaks into clip b's windows


def test_frame_index_zero_restarts_the_same_source():
    asm = WindowAssembler(W, CP)
    out = feed(asm, frames(5)[:-1] + frames(5))
    assert [r.frame.frame_index for r in out] == [0, 1, 2, 3, 0, 1, 2, 3, 4]


def test_out_of_order_frames_are_refused():
    asm = WindowAssembler(W, CP)
    fs = frames(10)
    feed(asm, fs[:5])
    with pytest.raises(InvalidInputError) as e:
        asm.push(fs[3])
    assert e.value.args[1] == "out_of_order"
    late = StreamFrame("M/a/0", 5, fs[4].source_time, False, fs[5].features)
    with pytest.raises(InvalidInputError, match="source_time"):
        asm.push(late)
    assert len(feed(asm, fs[5:])) == 10  # still fine afterwards


def test_live_mode_publishes_on_arrival_with_the_future_padded():
    asm = WindowAssembler(W, CP, live_pad_future=True)
    fs = frames(12)
    for f in fs:
        out = asm.push(f)
        assert [r.frame.frame_index for r in out] == [f.frame_index]
        r = out[0]
        assert r.future_padded
        np.testing.assert_array_equal(r.window[W:], np.tile(f.features, (W + 1, 1)))  # future = the frame itself
        past = clip_windows(np.stack([g.features for g in fs]), W, 2)[f.frame_index][:W]
        np.testing.assert_array_equal(r.window[:W], past)

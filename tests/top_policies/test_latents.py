"""Latent cache of the trainers: a hit returns exactly what encoding gives, without encoding;
a broken file is recomputed; other clips or another encoder give another file."""

import os

import numpy as np
import pytest

from tests.conftest import SynthClip
from top_policies import latents as L
from top_policies.vae.runtime import EncoderRuntime


@pytest.fixture(scope="module")
def encoder():
    return EncoderRuntime(os.path.join(os.path.dirname(__file__), "..", "..", "models", "vae"))


def test_cache_hit_equals_encoding_and_skips_it(encoder, tmp_path, monkeypatch):
    clips = [SynthClip(i, frames=150) for i in range(2)]
    first = L.cached_clip_latents(encoder, clips, str(tmp_path))
    direct = [L.clip_latents(encoder, c.positions, c.velocities) for c in clips]
    assert all(np.array_equal(a, b) for a, b in zip(first, direct, strict=True))
    files = os.listdir(tmp_path)
    assert len(files) == 1 and files[0].endswith(".npz")  # no temporary file left behind

    def no_encoding(*a, **k):
        raise AssertionError("a cache hit must not encode")

    monkeypatch.setattr(L, "clip_latents", no_encoding)
    again = L.cached_clip_latents(encoder, clips, str(tmp_path))
    assert all(np.array_equal(a, b) for a, b in zip(again, direct, strict=True))
    monkeypatch.undo()

    # a truncated cache file is recomputed and rewritten
    path = tmp_path / files[0]
    path.write_bytes(path.read_bytes()[:100])
    fixed = L.cached_clip_latents(encoder, clips, str(tmp_path))
    assert all(np.array_equal(a, b) for a, b in zip(fixed, direct, strict=True))

    # other samples: another file
    moved = SynthClip(1, frames=150, amp=0.5)
    L.cached_clip_latents(encoder, [clips[0], moved], str(tmp_path))
    assert len(os.listdir(tmp_path)) == 2
    # no cache at all
    assert len(L.cached_clip_latents(encoder, clips, None)) == 2

"""Latents of whole clips: z for every source frame (the window centred on it), as the
motion_encoder node would publish them for a bag. Used by the training environments and the
fast evaluation, so both condition on exactly what the graph sees."""

from __future__ import annotations

import numpy as np

from top_policies.vae.features import build_frames, clip_windows, window_stride


def clip_latents(encoder, positions: np.ndarray, velocities: np.ndarray, batch: int = 2048) -> np.ndarray:
    """(T, 15) positions/velocities -> (T, latent_dim) float32, edge-padded windows at clip ends."""
    frames = build_frames(positions, velocities)
    stride = window_stride(encoder.control_period)
    windows = clip_windows(frames, encoder.window_half, stride)
    out = [encoder.encode(windows[i : i + batch]) for i in range(0, len(windows), batch)]
    return np.concatenate(out).astype(np.float32)


def _fingerprint(encoder, clips) -> str:
    """Hash of what the latents depend on: the encoder's weights and window, and every clip's
    id and samples. Any change gives another cache file."""
    import hashlib

    h = hashlib.sha256()
    with open(encoder.path, "rb") as f:
        h.update(f.read())
    h.update(f"{encoder.window_half} {encoder.control_period}".encode())
    for c in clips:
        h.update(c.source_id.encode())
        h.update(np.ascontiguousarray(c.positions, dtype=np.float64).tobytes())
        h.update(np.ascontiguousarray(c.velocities, dtype=np.float64).tobytes())
    return h.hexdigest()[:24]


def cached_clip_latents(encoder, clips, cache_dir: str | None = "cache/latents") -> list[np.ndarray]:
    """:func:`clip_latents` of every clip, stored in ``cache_dir`` under a fingerprint of the
    encoder and the clips (minutes of encoding for a training set, a second to load). The file is
    written to a temporary name and renamed, so an interrupted run never leaves a partial cache;
    an unreadable or mismatching file is recomputed. ``cache_dir=None`` disables the cache."""
    import os
    import zipfile

    path = os.path.join(cache_dir, f"{_fingerprint(encoder, clips)}.npz") if cache_dir else None
    if path and os.path.exists(path):
        try:
            with np.load(path) as f:
                out = [f[f"z{i}"] for i in range(len(clips))]
            if all(len(z) == len(c.positions) for z, c in zip(out, clips, strict=True)):
                return out
        except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile):
            pass  # unreadable: encode again and overwrite
    out = [clip_latents(encoder, c.positions, c.velocities) for c in clips]
    if path:
        os.makedirs(cache_dir, exist_ok=True)
        tmp = f"{path}.{os.getpid()}.tmp.npz"
        np.savez(tmp, **{f"z{i}": z for i, z in enumerate(out)})
        os.replace(tmp, path)
    return out

"""Motion-prior network and losses: shapes, parameter count, loss terms, KL schedule."""

import math

import numpy as np
import pytest
import torch

from top_core.rotations import IDENTITY_6D, matrix_to_6d, sixd_to_matrix
from top_policies.vae.config import LossConfig, ModelConfig
from top_policies.vae.features import FrameLayout, build_frames, clip_windows, window_indices, window_stride
from top_policies.vae.losses import cyclical_beta, kl_divergence, reconstruction_terms, vae_loss
from top_policies.vae.model import MotionVAE, count_parameters
from top_policies.vae.model import sixd_to_matrix as sixd_to_matrix_torch

torch.set_num_threads(1)
LAYOUT = FrameLayout(15)


def rotz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_frame_layout_of_the_g1():
    assert LAYOUT.dim == 39 and LAYOUT.out_dim == 36
    assert (LAYOUT.orientation, LAYOUT.q, LAYOUT.dq) == (slice(3, 9), slice(9, 24), slice(24, 39))
    f = build_frames(np.ones((4, 15)), 2 * np.ones((4, 15)))
    assert f.shape == (4, 39)
    np.testing.assert_array_equal(f[:, LAYOUT.orientation], np.tile(IDENTITY_6D, (4, 1)))
    assert np.all(f[:, LAYOUT.q] == 1) and np.all(f[:, LAYOUT.dq] == 2)


def test_windows_take_every_second_source_frame_and_repeat_the_edges():
    assert window_stride(0.02, 0.01) == 2
    idx = window_indices(10, np.array([0, 5, 9]), window_half=2, stride=2)
    np.testing.assert_array_equal(idx, [[0, 0, 0, 2, 4], [1, 3, 5, 7, 9], [5, 7, 9, 9, 9]])
    frames = np.arange(10, dtype=float)[:, None]
    w = clip_windows(frames, 2, 2)
    assert w.shape == (10, 5, 1) and w[5, :, 0].tolist() == [1, 3, 5, 7, 9]


@pytest.mark.parametrize("w", [15, 30, 60])
def test_shapes(w):
    vae = MotionVAE(ModelConfig(window_half=w))
    x = torch.randn(3, 2 * w + 1, LAYOUT.dim)
    out, mu, logvar = vae(x)
    assert out.shape == (3, 2 * w + 1, LAYOUT.out_dim)
    assert mu.shape == logvar.shape == (3, 64)
    assert vae.postprocess(out).shape == out.shape


def test_parameter_count_near_0_8_million():
    n = count_parameters(MotionVAE(ModelConfig()))
    assert 0.75e6 <= n <= 0.9e6, n


def test_gram_schmidt_matches_top_core():
    d6 = np.random.default_rng(0).normal(size=(5, 6))
    np.testing.assert_allclose(sixd_to_matrix_torch(torch.tensor(d6)).numpy(), sixd_to_matrix(d6), atol=1e-12)


def test_identical_input_gives_zero_reconstruction_loss():
    target = torch.randn(4, 9, LAYOUT.out_dim)
    t = reconstruction_terms(target.clone(), target, LAYOUT)
    assert all(float(v) == 0.0 for v in t.values())


def test_known_rotation_error():
    a = 0.3
    target = torch.zeros(2, 5, LAYOUT.out_dim)
    target[..., :6] = torch.tensor(IDENTITY_6D)
    pred = target.clone()
    pred[..., :6] = torch.tensor(matrix_to_6d(rotz(a)))
    # NOTE: a non-unit, non-orthogonal 6D gives the same matrix (Gram-Schmidt): scale and shear it
    pred[..., :3] *= 3.0
    pred[..., 3:6] += 0.5 * pred[..., :3]
    t = reconstruction_terms(pred, target, LAYOUT)
    assert float(t["rot"]) == pytest.approx(4 * (1 - math.cos(a)) / 9, rel=1e-5)
    assert float(t["q"]) == 0.0 and float(t["dq"]) == 0.0


def test_joint_terms_and_weights():
    target = torch.zeros(1, 3, LAYOUT.out_dim)
    target[..., :6] = torch.tensor(IDENTITY_6D)
    pred = target.clone()
    pred[..., LAYOUT.out_q] += 2.0  # squared error 4 on q
    pred[..., LAYOUT.out_dq] += 1.0  # squared error 1 on dq
    cfg = LossConfig(w_rot=1.0, w_q=1.0, w_dq=0.5)
    mu, logvar = torch.zeros(1, 8), torch.zeros(1, 8)
    terms = vae_loss(pred, target, mu, logvar, LAYOUT, cfg, beta=0.002)
    assert float(terms.q) == pytest.approx(4.0) and float(terms.dq) == pytest.approx(1.0)
    assert float(terms.recon) == pytest.approx(4.5)
    assert float(terms.kl) == 0.0 and float(terms.total) == pytest.approx(4.5)


def test_kl_of_a_known_gaussian():
    mu = torch.tensor([[1.0, 0.0]])
    logvar = torch.tensor([[0.0, math.log(4.0)]])
    # 0.5 * (mu^2 + var - 1 - log var) per dimension
    expected = 0.5 * (1.0 + 0.0) + 0.5 * (4.0 - 1.0 - math.log(4.0))
    assert float(kl_divergence(mu, logvar)) == pytest.approx(expected)


def test_cyclical_kl_schedule():
    total = 700  # 7 cycles of 100 steps, ramp over the first 50
    beta = [cyclical_beta(s, total, 0.002, 7, 0.5) for s in range(total)]
    assert beta[0] == 0.0 and beta[100] == 0.0 and beta[600] == 0.0
    assert beta[25] == pytest.approx(0.001) and beta[125] == pytest.approx(0.001)
    assert beta[50] == pytest.approx(0.002) and beta[99] == pytest.approx(0.002) and beta[675] == pytest.approx(0.002)
    assert max(beta) == pytest.approx(0.002)
    assert sum(1 for s in range(1, total) if beta[s] < beta[s - 1]) == 6  # six resets after the first cycle


def test_statistics_fold_into_the_model():
    vae = MotionVAE(ModelConfig(window_half=4, channels=(8, 8, 8, 8)))
    mean, std = np.arange(39.0), np.full(39, 2.0)
    mean[:3] = 0.0
    vae.set_statistics(mean, std)
    assert vae.mean[LAYOUT.orientation].tolist() == [0.0] * 6 and vae.std[LAYOUT.orientation].tolist() == [1.0] * 6
    x = torch.tensor(build_frames(np.full((9, 15), 9.0), np.zeros((9, 15)), root=[1.0, 2.0, 3.0]), dtype=torch.float32)
    pre = vae.preprocess(x[None])
    assert torch.all(pre[0, :, :3] == 0)  # root relative to the centre frame
    assert pre[0, 0, 9].item() == pytest.approx((9.0 - 9.0) / 2.0)
    out = torch.zeros(1, 9, LAYOUT.out_dim)
    raw = vae.postprocess(out)
    assert raw[0, 0, 6].item() == pytest.approx(9.0)  # q mean of joint 0 is mean[9]

"""PSNR and SSIM (``dtwm_data.pixel_metrics``) against scikit-image, the paper's reference."""

from __future__ import annotations

import numpy as np
import pytest
from skimage.metrics import peak_signal_noise_ratio, structural_similarity

from dtwm_data import pixel_metrics as metrics


@pytest.fixture(scope="module")
def fixed_images():
    rng = np.random.default_rng(42)
    gt = rng.integers(0, 256, size=(4, 40, 56, 3), dtype=np.uint8)
    noise = rng.integers(-40, 41, size=gt.shape)
    pred = np.clip(gt.astype(int) + noise, 0, 255).astype(np.uint8)
    return pred, gt


def test_psnr_equals_skimage_over_full_rgb_frames(fixed_images):
    pred, gt = fixed_images
    ours = metrics.psnr_frames(pred, gt)
    ref = [peak_signal_noise_ratio(gt[i], pred[i], data_range=255) for i in range(len(gt))]
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-10)
    mse = np.mean((pred[0].astype(float) - gt[0]) ** 2)
    assert ours[0] == pytest.approx(10 * np.log10(255**2 / mse), abs=1e-10)


def test_psnr_of_identical_frames_is_infinite(fixed_images):
    _, gt = fixed_images
    assert np.isinf(metrics.psnr_frames(gt, gt)).all()


def test_clip_psnr_pools_the_squared_error_over_every_frame(fixed_images):
    pred, gt = fixed_images
    mse, db = metrics.clip_mse_psnr(pred, gt)
    assert mse == np.mean((pred.astype(np.float64) - gt.astype(np.float64)) ** 2)
    assert db == 10 * np.log10(255.0**2 / mse)
    # pooled, not the mean of the per-frame figures (frames with different errors differ)
    half = pred.copy()
    half[:2] = gt[:2]
    assert metrics.clip_mse_psnr(half, gt)[1] != pytest.approx(np.mean(metrics.psnr_frames(half[2:], gt[2:])))
    assert metrics.clip_mse_psnr(gt, gt) == (0.0, float("inf"))


def test_ssim_equals_skimage_on_channel_mean(fixed_images):
    pred, gt = fixed_images
    ours = metrics.ssim_frames(pred, gt)
    ref = [structural_similarity(gt[i].mean(-1), pred[i].mean(-1), data_range=255) for i in range(len(gt))]
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-12)
    assert np.all(ours < 1)
    np.testing.assert_allclose(metrics.ssim_frames(gt, gt), 1.0)


def test_shape_mismatch_is_an_error(fixed_images):
    pred, gt = fixed_images
    with pytest.raises(ValueError, match="differ in shape"):
        metrics.psnr_frames(pred[:, :-1], gt)

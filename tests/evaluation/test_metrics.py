"""Pixel metrics against scikit-image's own functions, resizing, degradations, sharpness."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from skimage.metrics import peak_signal_noise_ratio, structural_similarity

from dtwm_data import pixel_metrics as metrics  # PSNR and SSIM live below the evaluation
from dtwm_data.video_io import resize_frames
from dtwm_eval import metrics as degradations
from dtwm_eval.sharpness import laplacian_variance, sharpness_scores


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


def test_resize_is_bilinear_to_the_scored_size():
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 256, size=(2, 384, 512, 3), dtype=np.uint8)
    out = resize_frames(frames, (320, 432), "bilinear")
    assert out.shape == (2, 320, 432, 3) and out.dtype == np.uint8
    np.testing.assert_array_equal(out[1], cv2.resize(frames[1], (432, 320), interpolation=cv2.INTER_LINEAR))
    assert resize_frames(out, (320, 432), "bilinear") is out


def test_blur_raises_psnr_and_ssim_on_synthetic_clips(small_pair):
    gt, pred = small_pair
    p, g = pred[13:], gt.frames[13:]
    psnr = [metrics.psnr_frames(p, g).mean()]
    ssim = [metrics.ssim_frames(p, g).mean()]
    for sigma in (1, 2, 3):
        pb = degradations.gaussian_blur_frames(p, sigma)
        psnr.append(metrics.psnr_frames(pb, g).mean())
        ssim.append(metrics.ssim_frames(pb, g).mean())
    assert np.all(np.diff(psnr) > 0), psnr
    assert np.all(np.diff(ssim) > 0), ssim


def test_mean_std_matching_copies_the_ground_truth_moments(small_pair):
    gt, _ = small_pair
    g8 = gt.frames[13:20]
    hedged = np.clip((g8.astype(float) - 128) * 0.6 + 100, 0, 255).astype(np.uint8)  # dim, low contrast
    matched = degradations.match_mean_std(hedged, g8)
    g, m = g8.astype(float), matched.astype(float)
    np.testing.assert_allclose(m.mean(axis=(1, 2)), g.mean(axis=(1, 2)), atol=1.0)
    np.testing.assert_allclose(m.std(axis=(1, 2)), g.std(axis=(1, 2)), rtol=0.05)
    assert metrics.psnr_frames(matched, g8).mean() > metrics.psnr_frames(hedged, g8).mean() + 10


def test_photometric_differences_have_the_sign_of_the_change(small_pair):
    gt, _ = small_pair
    g = gt.frames[13:17]
    flat = np.clip((g.astype(float) - 128) * 0.5 + 118, 0, 255).astype(np.uint8)  # lower contrast, darker
    grey = np.repeat(g.mean(-1, keepdims=True).astype(np.uint8), 3, axis=-1)  # no saturation
    d = degradations.photometric_differences(flat, g)
    assert np.all(d["contrast_diff"] < -5) and np.all(d["brightness_diff"] < 0)
    assert np.all(degradations.photometric_differences(grey, g)["saturation_diff"] < 0)


def test_sharpness_falls_with_blur(small_pair):
    gt, _ = small_pair
    g = gt.frames[13:]
    blurred = degradations.gaussian_blur_frames(g, 2.0)
    assert np.all(laplacian_variance(blurred) < laplacian_variance(g))
    s = sharpness_scores(blurred, g)
    assert 0 < s["sharpness_ratio"] < 1
    assert s["sharpness_ratio"] == pytest.approx(s["sharp_pred"] / s["sharp_gt"])
    assert sharpness_scores(g, g)["sharpness_ratio"] == pytest.approx(1.0)

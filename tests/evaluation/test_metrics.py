"""Degradations and sharpness (the pixel metrics themselves: tests/data/test_pixel_metrics.py)."""

from __future__ import annotations

import numpy as np
import pytest

from dtwm_data import pixel_metrics as metrics  # PSNR and SSIM live below the evaluation
from dtwm_eval import metrics as degradations
from dtwm_eval.sharpness import laplacian_variance, sharpness_scores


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

"""Degradations and photometric probes on top of the pixel metrics (PSNR and SSIM themselves:
``dtwm_data.pixel_metrics``, shared with the model).

All functions take uint8 RGB frames ``(T, H, W, 3)`` (or one ``(H, W, 3)`` frame) and return
one value per frame; averaging over the scored window happens in :mod:`dtwm_eval.scoring`.
"""

from __future__ import annotations

import cv2
import numpy as np

from dtwm_data.pixel_metrics import check_pair, gray_mean


def gaussian_blur_frames(frames: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian blur of width ``sigma`` px per frame (kernel covering +-4 sigma), uint8 out."""
    ksize = 2 * int(np.ceil(4.0 * sigma)) + 1
    out = np.empty_like(frames)
    for i, frame in enumerate(frames):
        out[i] = cv2.GaussianBlur(frame, (ksize, ksize), sigmaX=sigma, sigmaY=sigma,
                                  borderType=cv2.BORDER_REFLECT_101)
    return out


def match_mean_std(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Photometric probe: each prediction frame's per-channel mean and std set to the ground
    truth's, so PSNR afterwards measures what global brightness/contrast does not explain."""
    check_pair(pred, gt)
    p = pred.astype(np.float64)
    g = gt.astype(np.float64)
    axes = (1, 2)  # over H, W; per frame and channel
    p_mean, p_std = p.mean(axis=axes, keepdims=True), p.std(axis=axes, keepdims=True)
    g_mean, g_std = g.mean(axis=axes, keepdims=True), g.std(axis=axes, keepdims=True)
    scale = np.where(p_std > 1e-6, g_std / np.maximum(p_std, 1e-6), 0.0)
    matched = (p - p_mean) * scale + g_mean
    return np.clip(np.rint(matched), 0, 255).astype(np.uint8)


def saturation(frames: np.ndarray) -> np.ndarray:
    """Per-frame mean HSV saturation in grey levels (OpenCV's 0..255 S channel)."""
    return np.array(
        [cv2.cvtColor(f, cv2.COLOR_RGB2HSV)[..., 1].mean() for f in frames], dtype=np.float64
    )


def photometric_differences(pred: np.ndarray, gt: np.ndarray) -> dict[str, np.ndarray]:
    """Per-frame prediction minus ground truth, in grey levels: brightness (mean of the grey
    image), contrast (std of the grey image) and saturation (mean HSV S)."""
    check_pair(pred, gt)
    gp, gg = gray_mean(pred), gray_mean(gt)
    return {
        "brightness_diff": gp.mean(axis=(1, 2)) - gg.mean(axis=(1, 2)),
        "contrast_diff": gp.std(axis=(1, 2)) - gg.std(axis=(1, 2)),
        "saturation_diff": saturation(pred) - saturation(gt),
    }

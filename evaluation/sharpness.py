"""Sharpness (appendix "Sharpness"): variance of the Laplacian of the grayscale frame.

Per clip the score is the ratio of the mean over generated frames to the mean over ground-truth
frames in the scored window; 1 means as much high-frequency content as the ground truth.
"""

from __future__ import annotations

import cv2
import numpy as np


def laplacian_variance(frames: np.ndarray) -> np.ndarray:
    """``(T, H, W, 3)`` uint8 RGB -> ``(T,)`` variance of the Laplacian of each grey frame.

    The grey image is OpenCV's luminance conversion and the Laplacian its 3x3 aperture in
    float64, the standard variance-of-Laplacian focus measure.
    """
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3:
        raise ValueError(f"expected (T, H, W, 3) RGB frames, got {frames.shape}")
    out = np.empty(len(frames), dtype=np.float64)
    for i, frame in enumerate(frames):
        gray = cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY)
        out[i] = cv2.Laplacian(gray, cv2.CV_64F).var()
    return out


def sharpness_scores(pred: np.ndarray, gt: np.ndarray) -> dict[str, float]:
    """Clip sharpness: the two window means and their ratio (NaN when the ground truth is flat)."""
    sp = float(laplacian_variance(pred).mean())
    sg = float(laplacian_variance(gt).mean())
    return {"sharp_pred": sp, "sharp_gt": sg, "sharpness_ratio": sp / sg if sg > 0 else float("nan")}

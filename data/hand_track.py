"""Where each hand goes in a predicted clip: dark-glove tracking from the last observed location.

The predicted video carries no skeleton, and the two gloves look alike (dark), so each hand is
followed from its last observed position: in every predicted frame the dark pixels inside a
window centred on the previous estimate give the new centroid. This is the same silhouette
estimator the evaluation applies to ground truth and prediction (dark pixels in a crop centred
on a hand), used here causally so the planner message can say where each hand is predicted to
be without a second model.
"""

from __future__ import annotations

import numpy as np

DARK_THRESHOLD = 60
"""Grey level (0-255) below which a pixel counts as glove."""


def channel_mean(frames: np.ndarray, dtype=np.float64) -> np.ndarray:
    """Mean of the colour channels (the grey image the silhouettes and the paper's SSIM use),
    as ``dtype``. For uint8 frames the sum is taken in integers, which is exact: the same values
    as the float mean, without a float copy of the frames."""
    frames = np.asarray(frames)
    if frames.dtype == np.uint8:
        total = frames[..., 0].astype(np.uint16) + frames[..., 1] + frames[..., 2]
        return total.astype(dtype) / dtype(3)
    return frames.astype(dtype).mean(axis=-1)


def track_hands(frames: np.ndarray, start: np.ndarray, start_valid: np.ndarray,
                crop_frac: float = 0.25, min_pixels: int = 8,
                dark_threshold: int = DARK_THRESHOLD) -> tuple[np.ndarray, np.ndarray]:
    """Follow each hand through ``frames``.

    Args:
        frames: (N, H, W, 3) uint8 RGB predicted frames.
        start: (2, 2) normalised (y, x) of each hand at the last observed frame.
        start_valid: (2,) bool; a hand not visible at the start is not tracked.
        crop_frac: half-size of the search window as a fraction of the image height/width.
        min_pixels: fewer dark pixels than this in the window = hand not visible.

    Returns:
        centroids (N, 2, 2) float64 normalised (y, x), NaN where not visible, and
        visible (N, 2) bool.
    """
    frames = np.asarray(frames)
    n, h, w = frames.shape[:3]
    # a frame at a time: the grey image of all N frames at once was 4 bytes a pixel (20 MiB
    # for 36 frames at 320 x 432), and the node's memory rose by it while it scored
    dark = np.empty((n, h, w), dtype=bool)
    for i in range(n):
        dark[i] = channel_mean(frames[i], np.float32) < dark_threshold
    cent = np.full((n, 2, 2), np.nan)
    vis = np.zeros((n, 2), dtype=bool)
    ry, rx = max(1, int(crop_frac * h)), max(1, int(crop_frac * w))
    for hand in range(2):
        if not start_valid[hand] or not np.isfinite(start[hand]).all():
            continue
        cy, cx = start[hand, 0] * h, start[hand, 1] * w
        for i in range(n):
            y0, y1 = int(max(0, cy - ry)), int(min(h, cy + ry + 1))
            x0, x1 = int(max(0, cx - rx)), int(min(w, cx + rx + 1))
            ys, xs = np.nonzero(dark[i, y0:y1, x0:x1])
            if ys.size < min_pixels:
                continue  # keep searching around the last estimate
            cy, cx = y0 + ys.mean() + 0.5, x0 + xs.mean() + 0.5
            cent[i, hand] = (cy / h, cx / w)
            vis[i, hand] = True
    return cent, vis

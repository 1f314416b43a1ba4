"""The model's own uncertainty: how much S samples of one window disagree.

Pure numpy. From S predictions of the same window drawn with different initial noise:

* the **pixel spread**: per pixel, the standard deviation over the samples of the grey level
  (mean of R, G, B; 0..255), averaged over the predicted frames; the node publishes it as a
  ``mono8`` image (:func:`spread_image`: grey level = :data:`SPREAD_IMAGE_GAIN` x the standard
  deviation, so 255 means a standard deviation of 127.5 grey levels, the most two-valued
  samples can have);
* the **position spread** per hand and frame: the root-mean-square distance, in pixels, of the
  samples' tracked hand positions from their mean position (over the samples in which the
  hand is visible; NaN with fewer than two).

With one sample both are undefined (NaN), never 0: one draw says nothing about its spread.
"""

from __future__ import annotations

import warnings

import numpy as np

SPREAD_IMAGE_GAIN = 2.0
"""Grey level of the spread image per grey level of standard deviation."""


def pixel_spread(samples: np.ndarray) -> np.ndarray:
    """(H, W) float64 per-pixel spread of ``samples`` (S, N, H, W, 3) uint8; NaN when S < 2."""
    samples = np.asarray(samples)
    if samples.ndim != 5 or samples.shape[-1] != 3:
        raise ValueError(f"samples must be (S, N, H, W, 3), got {samples.shape}")
    if samples.shape[0] < 2:
        return np.full(samples.shape[2:4], np.nan)
    grey = samples.astype(np.float32).mean(axis=-1)  # (S, N, H, W)
    return grey.std(axis=0, dtype=np.float64).mean(axis=0)


def spread_image(spread: np.ndarray) -> np.ndarray:
    """(H, W) uint8 of a pixel spread (0 where undefined); scale :data:`SPREAD_IMAGE_GAIN`."""
    scaled = np.nan_to_num(np.asarray(spread, dtype=np.float64) * SPREAD_IMAGE_GAIN)
    return np.clip(np.rint(scaled), 0, 255).astype(np.uint8)


def position_spread(centroids: np.ndarray, visible: np.ndarray, hw: tuple[int, int]
                    ) -> np.ndarray:
    """(N, 2) RMS distance (px of an ``hw`` image) of the samples' hand positions from their
    mean; ``centroids`` (S, N, 2, 2) normalised (y, x), ``visible`` (S, N, 2) bool."""
    c = np.asarray(centroids, dtype=np.float64) * np.array(hw, dtype=np.float64)
    vis = np.asarray(visible, dtype=bool) & np.isfinite(c).all(axis=-1)
    c = np.where(vis[..., None], c, np.nan)
    count = vis.sum(axis=0)  # (N, 2)
    with warnings.catch_warnings():  # all-NaN columns (a hand no sample sees) are expected
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(c, axis=0)  # (N, 2, 2)
        sq = np.nansum(np.sum((c - mean[None]) ** 2, axis=-1), axis=0)  # (N, 2)
    return np.where(count >= 2, np.sqrt(sq / np.maximum(count, 1)), np.nan)


def sample_tracks(samples: np.ndarray, start: np.ndarray, start_valid: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Each sample's hand track from the t_K position, with the tracker the node publishes
    its predicted hand positions with (``dtwm_data.hand_track``): centroids (S, N, 2, 2)
    normalised (y, x) and visibility (S, N, 2)."""
    from dtwm_data.hand_track import track_hands

    tracks = [track_hands(s, start, start_valid) for s in samples]
    return np.stack([c for c, _ in tracks]), np.stack([v for _, v in tracks])


def summary(samples: np.ndarray, centroids: np.ndarray, visible: np.ndarray
            ) -> dict[str, float]:
    """Per-prediction figures: ``spread/pixel`` (mean pixel spread, grey levels) and
    ``spread/<hand>/position_px`` (mean over frames of the position spread, px of the samples'
    resolution); NaN where undefined."""
    from dtwm_data import keys

    hw = np.asarray(samples).shape[2:4]
    pos = position_spread(centroids, visible, hw)
    out = {"spread/pixel": float(np.nanmean(pixel_spread(samples)))
           if len(samples) > 1 else float("nan")}
    for h, hand in enumerate(keys.HANDS):
        col = pos[:, h][np.isfinite(pos[:, h])]
        out[f"spread/{hand}/position_px"] = float(col.mean()) if len(col) else float("nan")
    return out

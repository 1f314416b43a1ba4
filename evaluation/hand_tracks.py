"""Hand metrics measured from the frame-K position, which a blurred or frozen forecast cannot win.

The behaviour metrics of :mod:`dtwm_eval.hand_metrics` look inside a crop centred on the
*ground-truth* hand of every frame, so even noise spread evenly over that crop has its centroid
on the true hand. Here nothing after the last observed frame K positions the measurement:
prediction and ground truth are followed by one tracker (``dtwm_data.hand_track.track_hands``,
the estimator the ROS node publishes its predicted hand positions with, here with a tighter
window and darker threshold, ``TrackMetricConfig``), both started at the ground-truth hand
location of frame K. A frame in which the tracker finds no glove holds the
previous position, so a prediction that blurs the glove away scores like one that does not move
the hand, never better.

Columns (per clip, over the hands visible at frame K):

* ``hand_track_px``: mean distance in pixels between the two tracked positions over the scored
  frames (hand-position error from the frame-K position);
* ``release_timing_agree``: share of hands whose departure onset agrees: both stay within
  ``depart_px`` of their frame-K position over the window, or both leave it and the onset frames
  differ by at most ``onset_tolerance``. For a hand holding an object at K, departing is
  retracting after the release, which is the event the paper's argument says touch foresees;
* ``release_onset_err``: mean |onset_pred - onset_gt| in frames, a hand that never departs
  counted at one past the window (so "never" against "at the last frame" costs one frame).

A frozen forecast (frame K repeated) never departs: it agrees only where the real hand stays.

``observed_crop_centroid_px`` is the lighter variant the default-vs-trivial benchmark gates on:
silhouette centroids in crops centred on each hand's frame-K position (no tracker).
"""

from __future__ import annotations

import numpy as np

from dtwm_data.hand_track import track_hands

from .config import TrackMetricConfig

TRACK_METRICS = ("hand_track_px", "release_timing_agree", "release_onset_err")


def held_track(frames: np.ndarray, start: np.ndarray, start_valid: np.ndarray,
               cfg: TrackMetricConfig) -> np.ndarray:
    """(T, 2, 2) tracked (y, x) pixel positions of both hands, NaN for a hand not visible at K;
    a frame where the glove is not found holds the previous position (frame K's at first)."""
    h, w = frames.shape[1:3]
    cent, vis = track_hands(frames, start, start_valid, crop_frac=cfg.crop_frac,
                            min_pixels=cfg.min_pixels, dark_threshold=cfg.dark_threshold)
    px = np.full((len(frames), 2, 2), np.nan)
    scale = np.array([h, w], dtype=np.float64)
    for hand in range(2):
        if not start_valid[hand] or not np.isfinite(start[hand]).all():
            continue
        last = start[hand] * scale
        for t in range(len(frames)):
            if vis[t, hand]:
                last = cent[t, hand] * scale
            px[t, hand] = last
    return px


def departure_onset(track: np.ndarray, origin: np.ndarray, cfg: TrackMetricConfig) -> int | None:
    """First frame index (0-based in the window) from which a (T, 2) pixel track stays farther
    than ``depart_px`` from ``origin`` for ``hold_frames`` frames (or to the window's end)."""
    away = np.linalg.norm(track - origin[None], axis=-1) > cfg.depart_px  # (T,)
    n = len(away)
    for t in np.flatnonzero(away):
        if away[t:min(n, t + cfg.hold_frames)].all():
            return int(t)
    return None


def track_scores(pred: np.ndarray, gt: np.ndarray, start: np.ndarray, start_valid: np.ndarray,
                 cfg: TrackMetricConfig | None = None) -> dict[str, float]:
    """The three columns for one clip.

    ``pred``, ``gt``: (T, H, W, 3) uint8 scored frames (those after K); ``start`` (2, 2)
    normalised (y, x) ground-truth hand locations at frame K and ``start_valid`` (2,) bool.
    NaN when no hand is visible at K."""
    per_hand = hand_track_scores(pred, gt, start, start_valid, cfg)
    if not per_hand:
        return {k: float("nan") for k in TRACK_METRICS}
    return {k: float(np.mean([s[k] for s in per_hand.values()])) for k in TRACK_METRICS}


def hand_track_scores(pred: np.ndarray, gt: np.ndarray, start: np.ndarray, start_valid: np.ndarray,
                      cfg: TrackMetricConfig | None = None) -> dict[int, dict[str, float]]:
    """:func:`track_scores` of each hand visible at K on its own ({hand index: columns}), from
    one tracking of each video (the tracker follows the hands independently, so a hand's
    columns equal ``track_scores`` with only that hand valid)."""
    return hand_track_scores_many([pred], gt, start, start_valid, cfg)[0]


def hand_track_scores_many(preds, gt: np.ndarray, start: np.ndarray, start_valid: np.ndarray,
                           cfg: TrackMetricConfig | None = None) -> list[dict[int, dict[str, float]]]:
    """:func:`hand_track_scores` of each of ``preds`` against the one ``gt``, tracked once."""
    cfg = cfg or TrackMetricConfig()
    for pred in preds:
        if pred.shape != gt.shape:
            raise ValueError(f"track metrics: prediction {pred.shape} and ground truth {gt.shape} differ")
    start = np.asarray(start, dtype=np.float64)
    valid = np.asarray(start_valid, dtype=bool) & np.isfinite(start).all(axis=-1)
    if not valid.any():
        return [{} for _ in preds]
    tg = held_track(gt, start, valid, cfg)
    origin = start * np.array(gt.shape[1:3], dtype=np.float64)
    never = len(gt)  # "never departs" = one past the last window index
    onsets_g = {int(h): departure_onset(tg[:, h], origin[h], cfg) for h in np.flatnonzero(valid)}
    results = []
    for pred in preds:
        tp, out = held_track(pred, start, valid, cfg), {}
        for hand, og in onsets_g.items():
            op = departure_onset(tp[:, hand], origin[hand], cfg)
            a, b = never if op is None else op, never if og is None else og
            out[hand] = {
                "hand_track_px": float(np.linalg.norm(tp[:, hand] - tg[:, hand], axis=-1).mean()),
                "release_timing_agree": float((op is None) == (og is None) and abs(a - b) <= cfg.onset_tolerance),
                "release_onset_err": float(abs(a - b))}
        results.append(out)
    return results


def observed_crop_centroid_px(pred: np.ndarray, gt: np.ndarray, centroids: np.ndarray,
                              valid: np.ndarray, last: np.ndarray, last_valid: np.ndarray,
                              size: int = 160) -> float:
    """Silhouette-centroid distance in crops centred on each hand's location at frame K (known
    before the prediction), not on the ground truth: noise then centres on the last observed
    position -- where the trivial forecast's hand is -- so only real motion lowers it.

    ``pred``, ``gt`` (T, H, W, 3) uint8 frames after K; ``centroids`` (T, 2, 2) / ``valid``
    (T, 2) the ground-truth hands (only which frames count); ``last`` (2, 2) normalised (y, x)
    at frame K with ``last_valid`` (2,). NaN when nothing is measurable."""
    from .config import HandMetricConfig
    from .hand_metrics import centred_box, mask_centroid, silhouette

    thr, (h, w) = HandMetricConfig().dark_threshold, gt.shape[1:3]
    dist = []
    for hand in range(2):
        if not last_valid[hand]:
            continue
        box = centred_box((last[hand, 0] * h - 0.5, last[hand, 1] * w - 0.5), size, (h, w))
        y0, y1, x0, x1 = box
        for t in range(len(gt)):
            if not valid[t, hand]:
                continue
            cp = mask_centroid(silhouette(pred[t, y0:y1, x0:x1], thr), box)
            cg = mask_centroid(silhouette(gt[t, y0:y1, x0:x1], thr), box)
            if cp is not None and cg is not None:
                dist.append(float(np.linalg.norm(cp - cg)))
    return float(np.mean(dist)) if dist else float("nan")

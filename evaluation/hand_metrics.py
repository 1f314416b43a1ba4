"""Hand crops and hand-behaviour metrics (appendix "Evaluation protocol", "Hand-behavior metrics").

Two kinds of crop:

* the LPIPS_hand crop: one box per clip, the union of the rendered ground-truth skeleton pixels
  over the scored window, enlarged by 25% of its height and width on each side;
* the behaviour crop: a square per frame and hand centred on the ground-truth hand location,
  the same box on prediction and ground truth. Inside it the glove silhouette is the set of dark
  pixels and the optical flow is OpenCV's Farneback; every quantity comes from the same
  estimator on both videos, so its bias cancels in the comparison.

Per clip, frame (and hand) values are averaged before any pooling over clips.
"""

from __future__ import annotations

import cv2
import numpy as np

from dtwm_data.hand_track import channel_mean

from .config import HandMetricConfig

Box = tuple[int, int, int, int]  # (y0, y1, x0, x1), half-open, pixels

HAND_METRICS = (
    "hand_iou", "hand_centroid_px", "hand_area_ratio", "hand_dtw_px", "flow_dir", "flow_mag_ratio",
)


# ------------------------------------------------------------------------- LPIPS_hand crop
def skeleton_box(render: np.ndarray, margin: float = 0.25, min_pixels: int = 8) -> Box | None:
    """Union box of the drawn skeleton pixels of ``render`` ``(T, H, W, 3)`` (black background),
    enlarged by ``margin`` of its height and width on each side and clipped to the image.

    None when fewer than ``min_pixels`` pixels are drawn (no usable skeleton).
    """
    union = np.asarray(render).max(axis=-1).max(axis=0) > 0  # (H, W)
    if int(union.sum()) < min_pixels:
        return None
    ys, xs = np.nonzero(union)
    y0, y1, x0, x1 = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
    dy, dx = margin * (y1 - y0), margin * (x1 - x0)
    h, w = union.shape
    return (
        max(0, int(np.floor(y0 - dy))), min(h, int(np.ceil(y1 + dy))),
        max(0, int(np.floor(x0 - dx))), min(w, int(np.ceil(x1 + dx))),
    )


def crop_resize(frames: np.ndarray, box: Box, size: int) -> np.ndarray:
    """``(T, H, W, 3)`` -> ``(T, size, size, 3)``: the box of every frame, resized bilinearly."""
    y0, y1, x0, x1 = box
    return np.stack(
        [cv2.resize(f[y0:y1, x0:x1], (size, size), interpolation=cv2.INTER_LINEAR) for f in frames]
    )


# ------------------------------------------------------------------------- behaviour crops
def centred_box(center_yx: tuple[float, float], size: int, hw: tuple[int, int]) -> Box:
    """Square ``size`` box centred on ``center_yx`` (px), shifted to lie inside the image."""
    h, w = hw
    sh, sw = min(size, h), min(size, w)
    y0 = int(round(center_yx[0] - sh / 2))
    x0 = int(round(center_yx[1] - sw / 2))
    y0 = min(max(y0, 0), h - sh)
    x0 = min(max(x0, 0), w - sw)
    return (y0, y0 + sh, x0, x0 + sw)


def hand_boxes(centroids: np.ndarray, valid: np.ndarray, hw: tuple[int, int], size: int) -> list:
    """Per frame and hand the behaviour crop, or None where the ground-truth hand is absent.

    ``centroids`` ``(T, 2, 2)`` are normalised (y, x) = (pixel index + 0.5) / size, the
    convention of ``dtwm_data.skeleton.hand_centroids`` (``ClipSample.centroids``).
    """
    h, w = hw
    out = []
    for t in range(len(centroids)):
        row = []
        for hand in range(centroids.shape[1]):
            c = centroids[t, hand]
            ok = bool(valid[t, hand]) and np.all(np.isfinite(c))
            row.append(centred_box((c[0] * h - 0.5, c[1] * w - 0.5), size, hw) if ok else None)
        out.append(row)
    return out


def silhouette(crop: np.ndarray, dark_threshold: float) -> np.ndarray:
    """Glove silhouette: pixels of an RGB crop whose channel mean is below the threshold (the
    tracker's grey image, ``dtwm_data.hand_track.channel_mean``, in float32 as it uses)."""
    return channel_mean(crop, np.float32) < dark_threshold


def mask_centroid(mask: np.ndarray, box: Box) -> np.ndarray | None:
    """(y, x) in full-frame pixels of a crop mask's pixels, None when empty."""
    ys, xs = np.nonzero(mask)
    if len(ys) == 0:
        return None
    return np.array([ys.mean() + box[0], xs.mean() + box[2]])


# ------------------------------------------------------------------------------------ DTW
def dtw(a: np.ndarray, b: np.ndarray) -> tuple[float, int]:
    """Dynamic time warping of two trajectories ``(n, D)``, ``(m, D)`` with Euclidean cost.

    Returns the minimum accumulated cost over monotone warping paths with steps (1,0), (0,1),
    (1,1) from the first to the last pair, and the number of pairs on that path (among paths of
    equal cost, the shortest).
    """
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if len(a) == 0 or len(b) == 0:
        raise ValueError("DTW needs two non-empty trajectories")
    cost = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=-1)  # (n, m)
    n, m = cost.shape
    acc = np.full((n + 1, m + 1), np.inf)
    length = np.zeros((n + 1, m + 1), dtype=np.int64)
    acc[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            options = ((acc[i - 1, j - 1], length[i - 1, j - 1]), (acc[i - 1, j], length[i - 1, j]),
                       (acc[i, j - 1], length[i, j - 1]))
            best, best_len = min(options)
            acc[i, j] = cost[i - 1, j - 1] + best
            length[i, j] = best_len + 1
    return float(acc[n, m]), int(length[n, m])


def dtw_mean(a: np.ndarray, b: np.ndarray) -> float:
    """DTW distance in pixels: accumulated cost divided by the path length, i.e. the mean
    distance between aligned points (comparable with the per-frame centroid distance)."""
    total, steps = dtw(a, b)
    return total / steps


# ----------------------------------------------------------------------------------- flow
def farneback(prev: np.ndarray, nxt: np.ndarray, cfg: HandMetricConfig) -> np.ndarray:
    """Dense Farneback flow ``(h, w, 2)`` (dx, dy) between two RGB crops."""
    p = cv2.cvtColor(prev, cv2.COLOR_RGB2GRAY)
    n = cv2.cvtColor(nxt, cv2.COLOR_RGB2GRAY)
    f = cfg.farneback
    return cv2.calcOpticalFlowFarneback(
        p, n, None, f["pyr_scale"], int(f["levels"]), int(f["winsize"]), int(f["iterations"]),
        int(f["poly_n"]), f["poly_sigma"], int(f.get("flags", 0)),
    )


def _flow_pair(pred, gt, t, box, cfg) -> tuple[float, float, float]:
    """Direction agreement, predicted and ground-truth total magnitude for frames t-1 -> t."""
    y0, y1, x0, x1 = box
    fp = farneback(pred[t - 1, y0:y1, x0:x1], pred[t, y0:y1, x0:x1], cfg)
    fg = farneback(gt[t - 1, y0:y1, x0:x1], gt[t, y0:y1, x0:x1], cfg)
    mp, mg = np.linalg.norm(fp, axis=-1), np.linalg.norm(fg, axis=-1)
    moving = (mp > cfg.flow_min_magnitude) & (mg > cfg.flow_min_magnitude)
    if moving.any():
        cos = (fp[moving] * fg[moving]).sum(-1) / (mp[moving] * mg[moving])
        direction = float(cos.mean())
    else:
        direction = float("nan")
    return direction, float(mp.sum()), float(mg.sum())


# -------------------------------------------------------------------------------- per clip
def _nanmean(values: list[float]) -> float:
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    return float(v.mean()) if len(v) else float("nan")


def _silhouettes(preds, gt, boxes, cfg):
    """(hand, box, each prediction's silhouette, the ground-truth silhouette) of every box,
    frame by frame; the ground truth's is cut once for all of ``preds``."""
    for t, row in enumerate(boxes):
        for hand, box in enumerate(row):
            if box is not None:
                y0, y1, x0, x1 = box
                yield (hand, box, [silhouette(p[t, y0:y1, x0:x1], cfg.dark_threshold) for p in preds],
                       silhouette(gt[t, y0:y1, x0:x1], cfg.dark_threshold))


def _iou(sp: np.ndarray, sg: np.ndarray) -> float | None:
    union = np.logical_or(sp, sg).sum()
    return np.logical_and(sp, sg).sum() / union if union else None


def _silhouette_stats(pred, gt, boxes, cfg):
    """Per (frame, hand) IoU, centroid distance, areas, and the two centroid trajectories."""
    iou, dist, area_p, area_g = [], [], 0.0, 0.0
    traj_p = [[] for _ in range(len(boxes[0]))] if boxes else []
    traj_g = [[] for _ in range(len(boxes[0]))] if boxes else []
    for hand, box, (sp,), sg in _silhouettes([pred], gt, boxes, cfg):
        overlap = _iou(sp, sg)
        if overlap is not None:
            iou.append(overlap)
        area_p += sp.sum()
        area_g += sg.sum()
        cp, cg = mask_centroid(sp, box), mask_centroid(sg, box)
        if cp is not None and cg is not None:
            dist.append(float(np.linalg.norm(cp - cg)))
        if cp is not None:
            traj_p[hand].append(cp)
        if cg is not None:
            traj_g[hand].append(cg)
    return iou, dist, area_p, area_g, traj_p, traj_g


def hand_iou(pred: np.ndarray, gt: np.ndarray, centroids: np.ndarray, centroid_valid: np.ndarray,
             cfg: HandMetricConfig | None = None) -> float:
    """``hand_behaviour``'s ``hand_iou`` alone, without the flow and DTW it also computes (the
    node's self-evaluation needs only this one, several times a second)."""
    return hand_iou_many([pred], gt, centroids, centroid_valid, cfg)[0]


def hand_iou_many(preds, gt: np.ndarray, centroids: np.ndarray, centroid_valid: np.ndarray,
                  cfg: HandMetricConfig | None = None) -> list[float]:
    """:func:`hand_iou` of each of ``preds`` against the one ``gt``, whose silhouettes are cut
    once."""
    cfg = cfg or HandMetricConfig()
    for pred in preds:
        if pred.shape != gt.shape or len(centroids) != len(gt):
            raise ValueError(f"hand metrics: shapes {pred.shape}, {gt.shape}, {centroids.shape} disagree")
    boxes = hand_boxes(centroids, centroid_valid, gt.shape[1:3], cfg.crop_size)
    overlaps = [[] for _ in preds]
    for *_, sps, sg in _silhouettes(preds, gt, boxes, cfg):
        for found, sp in zip(overlaps, sps):
            v = _iou(sp, sg)
            if v is not None:
                found.append(v)
    return [_nanmean(v) for v in overlaps]


def hand_behaviour(
    pred: np.ndarray,
    gt: np.ndarray,
    centroids: np.ndarray,
    centroid_valid: np.ndarray,
    cfg: HandMetricConfig | None = None,
) -> dict[str, float]:
    """Hand-behaviour metrics of one clip over the frames given.

    ``pred``, ``gt``: ``(T, H, W, 3)`` uint8 at the scored resolution; ``centroids`` ``(T, 2, 2)``
    normalised (y, x) ground-truth hand locations and ``centroid_valid`` ``(T, 2)``.
    Returns ``hand_iou`` (mean over frames and hands), ``hand_centroid_px`` (silhouette centroid
    distance), ``hand_area_ratio`` (total predicted / ground-truth silhouette area),
    ``hand_dtw_px`` (DTW of the silhouette-centroid trajectories, mean over hands),
    ``flow_dir`` (mean cosine of the flow directions) and ``flow_mag_ratio`` (total predicted /
    ground-truth flow magnitude); NaN where a quantity is undefined for the clip.
    """
    cfg = cfg or HandMetricConfig()
    if pred.shape != gt.shape or len(centroids) != len(gt):
        raise ValueError(f"hand metrics: shapes {pred.shape}, {gt.shape}, {centroids.shape} disagree")
    boxes = hand_boxes(centroids, centroid_valid, gt.shape[1:3], cfg.crop_size)
    iou, dist, area_p, area_g, traj_p, traj_g = _silhouette_stats(pred, gt, boxes, cfg)
    dtws = [dtw_mean(np.array(p), np.array(g)) for p, g in zip(traj_p, traj_g) if p and g]
    directions, mag_p, mag_g = [], 0.0, 0.0
    for t in range(1, len(gt)):
        for box in boxes[t]:
            if box is not None:
                d, p, g = _flow_pair(pred, gt, t, box, cfg)
                directions.append(d)
                mag_p, mag_g = mag_p + p, mag_g + g
    nan = float("nan")
    return {
        "hand_iou": _nanmean(iou),
        "hand_centroid_px": _nanmean(dist),
        "hand_area_ratio": area_p / area_g if area_g > 0 else nan,
        "hand_dtw_px": _nanmean(dtws),
        "flow_dir": _nanmean(directions),
        "flow_mag_ratio": mag_p / mag_g if mag_g > 0 else nan,
    }

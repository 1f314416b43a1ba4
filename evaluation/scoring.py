"""Per-clip scoring: every metric of the protocol for one (prediction, ground truth) pair.

:class:`ClipScorer` turns a predicted clip and its ground truth into one score-file row
(:mod:`dtwm_eval.scores`). Columns, for the scored window (default clip frames 13..48):

* ``lpips``, ``psnr``, ``ssim`` - per-frame values averaged over the window, plus the cumulative
  horizons ``<metric>_w8``, ``_w16``, ``_w24`` (first N scored frames);
* ``lpips_hand`` - LPIPS on the enlarged skeleton crop (NaN without a usable skeleton);
* the hand-behaviour metrics of :mod:`dtwm_eval.hand_metrics`;
* ``hand_track_px``, ``release_timing_agree``, ``release_onset_err`` - measured from the hand's
  frame-K position (:mod:`dtwm_eval.hand_tracks`; NaN when the window starts at frame 0);
* ``sharp_pred``, ``sharp_gt``, ``sharpness_ratio``;
* with ``blur_sigmas``: ``lpips_blur1``, ``psnr_blur1``, ``ssim_blur1``, ... (the prediction
  blurred; the ground truth untouched);
* with ``photometric_probe``: ``psnr_matched`` (mean/std matched), ``psnr_bothblur`` (both
  blurred), ``brightness_diff``, ``contrast_diff``, ``saturation_diff`` (grey levels).

Every LPIPS-derived column carries the metric's suffix (``lpips_random_backbone``, ...) when
the scorer runs with a random AlexNet trunk.
"""

from __future__ import annotations

import cv2
import numpy as np

from dtwm_data import pixel_metrics
from dtwm_data.video_io import resize_frames

from . import hand_metrics, hand_tracks, metrics
from .config import ScoreConfig, blur_tag
from .horizon import cumulative_means, window_column
from .io import GroundTruthClip, PredictedClip
from .lpips_metric import LPIPSMetric
from .sharpness import sharpness_scores

_PROBE = ("psnr_matched", "psnr_bothblur", "brightness_diff", "contrast_diff", "saturation_diff")
_SHARP = ("sharp_pred", "sharp_gt", "sharpness_ratio")


def metric_columns(config: ScoreConfig, lpips_suffix: str | None) -> list[str]:
    """Column names a scorer with this config writes (``lpips_suffix`` None: no LPIPS)."""
    n = config.num_frames
    pixel = ["psnr", "ssim"] + ([] if lpips_suffix is None else ["lpips"])
    cols = []
    for m in pixel:
        for h in (*config.horizons, n):
            col = window_column(m, h, n)
            cols.append(col + lpips_suffix if m == "lpips" else col)
    if lpips_suffix is not None:
        cols.append("lpips_hand" + lpips_suffix)
    cols += list(hand_metrics.HAND_METRICS) + list(hand_tracks.TRACK_METRICS) + list(_SHARP)
    for s in config.blur_sigmas:
        tag = blur_tag(s)
        cols += [f"psnr_{tag}", f"ssim_{tag}"] + ([] if lpips_suffix is None else [f"lpips_{tag}{lpips_suffix}"])
    if config.photometric_probe:
        cols += list(_PROBE)
    return cols


def _nearest(render: np.ndarray, hw: tuple[int, int]) -> np.ndarray:
    if render.shape[1:3] == tuple(hw):
        return render
    return np.stack([cv2.resize(r, (hw[1], hw[0]), interpolation=cv2.INTER_NEAREST) for r in render])


class ClipScorer:
    """Scores clips with one :class:`ScoreConfig` and (optionally) one LPIPS metric."""

    def __init__(self, config: ScoreConfig | None = None, lpips: LPIPSMetric | None = None):
        self.config = config or ScoreConfig()
        self.lpips = lpips

    @property
    def suffix(self) -> str | None:
        return None if self.lpips is None else self.lpips.suffix

    @property
    def backbone(self) -> str:
        """'imagenet', 'random' or 'none': written to every row's ``lpips_backbone``."""
        if self.lpips is None:
            return "none"
        return "random" if self.lpips.random_backbone else "imagenet"

    @property
    def columns(self) -> list[str]:
        return metric_columns(self.config, self.suffix)

    def meta(self, clip_id: str, split: str, model: str, run: str) -> dict:
        """The metadata columns of a row scored by this scorer."""
        c = self.config
        return {"clip_id": clip_id, "split": split, "model": model, "run": str(run),
                "frame_start": c.frame_start, "frame_stop": c.frame_stop, "lpips_backbone": self.backbone}

    def windows(self, pred: PredictedClip | np.ndarray, gt: GroundTruthClip) -> tuple[np.ndarray, np.ndarray]:
        """The scored window of prediction and ground truth at the scored resolution."""
        c = self.config
        p = pred.window(c.frame_start, c.frame_stop) if isinstance(pred, PredictedClip) else np.asarray(pred)
        g = gt.frames[c.frame_start : c.frame_stop]
        if len(p) != len(g):
            raise ValueError(f"clip {gt.clip_id}: {len(p)} predicted frames for a window of {len(g)}")
        return resize_frames(p, c.score_hw, "bilinear"), resize_frames(g, c.score_hw, "bilinear")

    def score(self, pred: PredictedClip | np.ndarray, gt: GroundTruthClip) -> dict[str, float]:
        """All metric columns of one clip (``pred`` may be the window's frames directly)."""
        p, g = self.windows(pred, gt)
        row: dict[str, float] = {}
        self._pixel(p, g, row)
        self._hand(p, g, gt, row)
        row.update(sharpness_scores(p, g))
        if self.config.photometric_probe:
            self._probe(p, g, row)
        return row

    # ---------------------------------------------------------------------------- parts
    def _per_frame(self, name: str, values: np.ndarray, row: dict) -> None:
        c = self.config
        n = len(values)
        for h, v in cumulative_means(values, (*c.horizons, n)).items():
            row[window_column(name, h, n)] = v

    def _pixel(self, p: np.ndarray, g: np.ndarray, row: dict) -> None:
        blurred = {blur_tag(s): metrics.gaussian_blur_frames(p, s) for s in self.config.blur_sigmas}
        self._per_frame("psnr", pixel_metrics.psnr_frames(p, g), row)
        self._per_frame("ssim", pixel_metrics.ssim_frames(p, g), row)
        for tag, pb in blurred.items():
            row[f"psnr_{tag}"] = float(pixel_metrics.psnr_frames(pb, g).mean())
            row[f"ssim_{tag}"] = float(pixel_metrics.ssim_frames(pb, g).mean())
        if self.lpips is None:
            return
        d = self.lpips.distances(g, {"": p, **blurred})
        sfx = self.lpips.suffix
        n = len(p)
        for h, v in cumulative_means(d.pop(""), (*self.config.horizons, n)).items():
            row[window_column("lpips", h, n) + sfx] = v
        for tag, v in d.items():
            row[f"lpips_{tag}{sfx}"] = float(v.mean())

    def _hand(self, p: np.ndarray, g: np.ndarray, gt: GroundTruthClip, row: dict) -> None:
        c = self.config
        nan = float("nan")
        if self.lpips is not None:
            row["lpips_hand" + self.lpips.suffix] = nan
        if gt.skeleton is not None and self.lpips is not None:
            render = _nearest(gt.skeleton[c.frame_start : c.frame_stop], c.score_hw)
            box = hand_metrics.skeleton_box(render, c.hand_crop_margin, c.min_skeleton_pixels)
            if box is not None:
                pc = hand_metrics.crop_resize(p, box, c.hand_crop_size)
                gc = hand_metrics.crop_resize(g, box, c.hand_crop_size)
                row["lpips_hand" + self.lpips.suffix] = float(self.lpips(pc, gc).mean())
        if gt.centroids is None:
            row.update({m: nan for m in (*hand_metrics.HAND_METRICS, *hand_tracks.TRACK_METRICS)})
            return
        k = c.frame_start - 1  # the last observed frame: where both tracks start
        row.update({m: nan for m in hand_tracks.TRACK_METRICS} if k < 0 else hand_tracks.track_scores(
            p, g, gt.centroids[k], gt.centroid_valid[k], c.track))
        row.update(
            hand_metrics.hand_behaviour(
                p, g, gt.centroids[c.frame_start : c.frame_stop],
                gt.centroid_valid[c.frame_start : c.frame_stop], c.hand,
            )
        )

    def _probe(self, p: np.ndarray, g: np.ndarray, row: dict) -> None:
        s = self.config.probe_blur_sigma
        row["psnr_matched"] = float(pixel_metrics.psnr_frames(metrics.match_mean_std(p, g), g).mean())
        row["psnr_bothblur"] = float(
            pixel_metrics.psnr_frames(metrics.gaussian_blur_frames(p, s), metrics.gaussian_blur_frames(g, s)).mean()
        )
        for k, v in metrics.photometric_differences(p, g).items():
            row[k] = float(v.mean())

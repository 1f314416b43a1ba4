"""ClipScorer: one row per clip, consistent with the metric functions it combines.

LPIPS runs with a random AlexNet trunk here (see conftest), so its columns carry the
``_random_backbone`` suffix.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from dtwm_data import pixel_metrics as metrics
from dtwm_data.video_io import resize_frames
from dtwm_eval import hand_metrics
from dtwm_eval.config import ScoreConfig
from dtwm_eval.io import GroundTruthClip, PredictedClip
from dtwm_eval.scoring import ClipScorer, metric_columns


def test_row_has_every_column_and_consistent_values(small_pair, small_config, random_lpips):
    gt, pred = small_pair
    cfg = dataclasses.replace(small_config, blur_sigmas=(1.0, 2.0), photometric_probe=True)
    scorer = ClipScorer(cfg, random_lpips)
    row = scorer.score(PredictedClip(gt.clip_id, pred[13:], 13), gt)
    assert set(row) == set(scorer.columns)
    assert "lpips" not in row and "lpips_random_backbone" in row and "lpips_hand_random_backbone" in row
    p, g = pred[13:], gt.frames[13:]
    per_frame = random_lpips(p, g)
    assert row["lpips_random_backbone"] == pytest.approx(per_frame.mean(), rel=1e-6)
    assert row["lpips_w8_random_backbone"] == pytest.approx(per_frame[:8].mean(), rel=1e-6)
    assert row["psnr_w16"] == pytest.approx(metrics.psnr_frames(p[:16], g[:16]).mean())
    assert row["ssim"] == pytest.approx(metrics.ssim_frames(p, g).mean())
    assert row["psnr_blur2"] > row["psnr_blur1"] > row["psnr"]
    assert row["ssim_blur2"] > row["ssim_blur1"] > row["ssim"]
    box = hand_metrics.skeleton_box(gt.skeleton[13:], 0.25, 8)
    crop = lambda x: hand_metrics.crop_resize(x, box, cfg.hand_crop_size)  # noqa: E731
    assert row["lpips_hand_random_backbone"] == pytest.approx(random_lpips(crop(p), crop(g)).mean(), rel=1e-6)
    assert 0 <= row["hand_iou"] <= 1 and row["hand_centroid_px"] > 0


def test_full_clip_prediction_and_model_resolution_are_handled(small_pair, small_config):
    gt, pred = small_pair
    scorer = ClipScorer(small_config, None)  # no LPIPS: the rest is still scored
    big = resize_frames(pred, (128, 192), "bilinear")  # stands in for the model's 384x512
    row_full = scorer.score(PredictedClip(gt.clip_id, big, 0), gt)
    row_tail = scorer.score(PredictedClip(gt.clip_id, big[13:], 13), gt)
    assert row_full == row_tail
    assert not any(c.startswith("lpips") for c in row_full)
    with pytest.raises(ValueError, match="scoring needs 13..48"):
        scorer.score(PredictedClip(gt.clip_id, big[20:], 20), gt)


def test_lpips_hand_is_nan_without_a_usable_skeleton(small_pair, small_config, random_lpips):
    gt, pred = small_pair
    blank = GroundTruthClip(gt.clip_id, gt.frames, np.zeros_like(gt.skeleton), gt.centroids, gt.centroid_valid)
    row = ClipScorer(small_config, random_lpips).score(pred[13:], blank)
    assert np.isnan(row["lpips_hand_random_backbone"])
    assert np.isfinite(row["lpips_random_backbone"]) and np.isfinite(row["hand_iou"])
    bare = GroundTruthClip(gt.clip_id, gt.frames)
    row = ClipScorer(small_config, random_lpips).score(pred[13:], bare)
    assert np.isnan(row["lpips_hand_random_backbone"]) and np.isnan(row["hand_iou"])


def test_observed_window_for_the_reconstruction_row(small_pair, small_config):
    gt, pred = small_pair
    cfg = dataclasses.replace(small_config, frame_start=0, frame_stop=13, horizons=(4,))
    row = ClipScorer(cfg, None).score(PredictedClip(gt.clip_id, pred, 0), gt)
    assert row["psnr"] == pytest.approx(metrics.psnr_frames(pred[:13], gt.frames[:13]).mean())
    assert "psnr_w4" in row


def test_columns_and_config_validation():
    cols = metric_columns(ScoreConfig(blur_sigmas=(1.5,)), "")
    assert {"lpips", "lpips_w8", "lpips_hand", "psnr_blur1p5", "lpips_blur1p5"} <= set(cols)
    with pytest.raises(ValueError, match="horizons"):
        ScoreConfig(horizons=(40,))
    with pytest.raises(ValueError, match="window"):
        ScoreConfig(frame_start=30, frame_stop=20)
    with pytest.raises(ValueError, match=r"^HandMetricConfig\.dark_threshold: must lie in \(0, 255\), got 300"):
        ScoreConfig.from_dict({"hand": {"dark_threshold": 300}})
    with pytest.raises(ValueError, match=r"^TrackMetricConfig\.hold_frames: must be >= 1, got 0"):
        ScoreConfig.from_dict({"track": {"hold_frames": 0}})
    cfg = ScoreConfig.from_dict(ScoreConfig(blur_sigmas=(1, 2)).to_dict())
    assert cfg.blur_sigmas == (1.0, 2.0) and cfg.hand.crop_size == 96

"""Offline scoring of one forecast with the evaluation library, composed independently of
``dtwm_eval.online`` (the reference the online self-evaluation is tested against)."""

from __future__ import annotations

import cv2
import numpy as np

from dtwm_data import keys


def offline_scores(forecast, gt_camera, joints, valid, camera_hw=(keys.CAMERA_H, keys.CAMERA_W)):
    """``forecast`` (N, h, w, 3) uint8; ``gt_camera`` (N, H, W, 3) the camera frames K+1..K+N;
    ``joints`` (N + 1, 2, 21, 3) / ``valid`` (N + 1, 2) from frame K on. Scores at 320 x 432."""
    from benchmarks.self_eval_scoring import library_hand_scores
    from dtwm_data.pixel_metrics import psnr_frames, ssim_frames
    from dtwm_data.skeleton import Pinhole, hand_centroids, render_skeletons
    from dtwm_data.video_io import resize_frames

    hw = (keys.CACHE_H, keys.CACHE_W)
    gt = np.stack([cv2.resize(f, hw[::-1], interpolation=cv2.INTER_AREA) for f in gt_camera])
    cam = Pinhole.wilor_default(camera_hw[1], camera_hw[0])
    cen, ok = hand_centroids(render_skeletons(joints, valid, cam, hw))
    pred = resize_frames(forecast, hw, "bilinear")
    psnr = psnr_frames(pred, gt)
    out = {"psnr": float(np.mean(psnr[np.isfinite(psnr)])),
           "ssim": float(np.mean(ssim_frames(pred, gt)))}
    return {**out, **library_hand_scores(pred, gt, cen[1:], ok[1:], cen[0], ok[0])}

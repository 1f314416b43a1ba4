"""Pixel metrics both the model and the evaluation score with (appendix "PSNR and SSIM").

PSNR (per frame and pooled over a clip) and SSIM live here, below both ``dtwm_model`` (the
held-out check during training, ``dtwm predict``'s per-clip figure) and ``dtwm_eval`` (the
paper's tables), so neither imports the other for them.

All functions take uint8 RGB frames ``(T, H, W, 3)`` (or one ``(H, W, 3)`` frame) and return
one value per frame; averaging over the scored window happens in ``dtwm_eval.scoring``.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .hand_track import channel_mean

_MAX = 255.0
_SQUARES = np.arange(256, dtype=np.int64) ** 2


def check_pair(pred: np.ndarray, gt: np.ndarray) -> None:
    if pred.shape != gt.shape:
        raise ValueError(f"prediction {pred.shape} and ground truth {gt.shape} differ in shape")
    if pred.ndim not in (3, 4) or pred.shape[-1] != 3:
        raise ValueError(f"expected RGB frames (..., H, W, 3), got {pred.shape}")


def _squared_errors(pred: np.ndarray, gt: np.ndarray) -> tuple[np.ndarray, int]:
    """Per-frame sums of squared errors over all RGB pixels (exact integers, (T,) int64) and
    the number of values per frame."""
    check_pair(pred, gt)
    if pred.ndim == 3:
        pred, gt = pred[None], gt[None]
    n = int(np.prod(pred.shape[1:]))
    if pred.dtype == np.uint8 and gt.dtype == np.uint8:  # exact: a histogram of |differences|
        return np.array([np.bincount(cv2.absdiff(p, g).ravel(), minlength=256) @ _SQUARES
                         for p, g in zip(pred, gt)], dtype=np.int64), n
    # exact integer squared error: uint8 differences fit int16, their squares int32
    diff = np.asarray(pred).astype(np.int16) - np.asarray(gt).astype(np.int16)
    sq = np.square(diff, dtype=np.int32).reshape(len(diff), -1)  # (T, H*W*3)
    return sq.sum(axis=1, dtype=np.int64), n


def psnr_frames(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Per-frame PSNR = 10 log10(255^2 / MSE) over all RGB pixels of the frame (dB).

    Identical frames give +inf, as scikit-image's ``peak_signal_noise_ratio`` does.
    """
    sums, n = _squared_errors(pred, gt)
    with np.errstate(divide="ignore"):
        return 10.0 * np.log10(_MAX * _MAX / (sums / n))


def clip_mse_psnr(pred: np.ndarray, gt: np.ndarray) -> tuple[float, float]:
    """(MSE, PSNR in dB) of a whole clip: the squared error pooled over every frame and pixel
    (``dtwm predict``'s per-clip figure; the paper's PSNR is the mean of :func:`psnr_frames`).
    Identical clips give PSNR +inf."""
    sums, n = _squared_errors(pred, gt)
    mse = float(sums.sum() / (n * len(sums)))
    return mse, (float("inf") if mse == 0 else 10 * math.log10(_MAX * _MAX / mse))


def gray_mean(frames: np.ndarray) -> np.ndarray:
    """Mean of the colour channels as float64 (the grey image the paper's SSIM uses)."""
    return channel_mean(frames, np.float64)


SSIM_WIN = 7  # scikit-image's defaults: a 7x7 uniform window, sample covariance, K1, K2
SSIM_K = (0.01, 0.03)


def ssim_frames(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Per-frame SSIM: scikit-image's ``structural_similarity`` on the channel mean, data range
    255, default settings (mean over the pixels 3 or more from the border).

    The same formula on OpenCV box filters, one frame at a time: it equals scikit-image within
    1e-12 (a test) and takes a fifth of its time, which the node's self-evaluation needs (two
    forecasts of 36 frames at 320x432 per prediction, on the cores the model runs on)."""
    return ssim_frames_many([pred], gt)[0]


def ssim_frames_many(preds, gt: np.ndarray) -> list[np.ndarray]:
    """:func:`ssim_frames` of each of ``preds`` against the one ``gt``, whose grey image, mean
    and variance are filtered once per frame for all of them (the self-evaluation scores the
    forecast and the held frame against the same frames)."""
    for pred in preds:
        check_pair(pred, gt)
    if gt.ndim == 3:
        preds, gt = [p[None] for p in preds], gt[None]
    win, pad = SSIM_WIN, (SSIM_WIN - 1) // 2
    cov = win * win / (win * win - 1.0)
    c1, c2 = (SSIM_K[0] * _MAX) ** 2, (SSIM_K[1] * _MAX) ** 2

    def box(a):  # the border mode never reaches the pixels averaged (pad >= window radius)
        return cv2.boxFilter(a, -1, (win, win), normalize=True, borderType=cv2.BORDER_REFLECT)

    out = [np.empty(len(gt), dtype=np.float64) for _ in preds]
    for i, frame_g in enumerate(gt):  # a frame at a time stays in cache
        x = gray_mean(frame_g)
        ux = box(x)
        vx = cov * (box(x * x) - ux * ux)
        for scores, pred in zip(out, preds):
            y = gray_mean(pred[i])
            uy = box(y)
            vy, vxy = cov * (box(y * y) - uy * uy), cov * (box(x * y) - ux * uy)
            s = ((2 * ux * uy + c1) * (2 * vxy + c2)) / ((ux * ux + uy * uy + c1) * (vx + vy + c2))
            scores[i] = s[pad:-pad, pad:-pad].mean()
    return out

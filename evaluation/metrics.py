"""Pixel metrics, resizing and degradations (appendix "PSNR and SSIM").

All functions take uint8 RGB frames ``(T, H, W, 3)`` (or one ``(H, W, 3)`` frame) and return
one value per frame; averaging over the scored window happens in :mod:`dtwm_eval.scoring`.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from dtwm_data.hand_track import channel_mean

_MAX = 255.0
_SQUARES = np.arange(256, dtype=np.int64) ** 2


def _check_pair(pred: np.ndarray, gt: np.ndarray) -> None:
    if pred.shape != gt.shape:
        raise ValueError(f"prediction {pred.shape} and ground truth {gt.shape} differ in shape")
    if pred.ndim not in (3, 4) or pred.shape[-1] != 3:
        raise ValueError(f"expected RGB frames (..., H, W, 3), got {pred.shape}")


def resize_frames(frames: np.ndarray, hw: tuple[int, int]) -> np.ndarray:
    """Bilinear resize of ``(T, H, W, 3)`` uint8 frames to ``hw``; a no-op at the same size."""
    frames = np.asarray(frames)
    if frames.shape[1:3] == tuple(hw):
        return frames
    out = np.empty((frames.shape[0], hw[0], hw[1], frames.shape[3]), dtype=frames.dtype)
    for i, frame in enumerate(frames):
        out[i] = cv2.resize(frame, (hw[1], hw[0]), interpolation=cv2.INTER_LINEAR)
    return out


def _squared_errors(pred: np.ndarray, gt: np.ndarray) -> tuple[np.ndarray, int]:
    """Per-frame sums of squared errors over all RGB pixels (exact integers, (T,) int64) and
    the number of values per frame."""
    _check_pair(pred, gt)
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
        _check_pair(pred, gt)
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
    _check_pair(pred, gt)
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
    _check_pair(pred, gt)
    gp, gg = gray_mean(pred), gray_mean(gt)
    return {
        "brightness_diff": gp.mean(axis=(1, 2)) - gg.mean(axis=(1, 2)),
        "contrast_diff": gp.std(axis=(1, 2)) - gg.std(axis=(1, 2)),
        "saturation_diff": saturation(pred) - saturation(gt),
    }

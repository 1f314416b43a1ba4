"""Synthetic clips for tests and benchmarks: smooth textured frames with moving dark blobs.

A ground-truth clip has a smooth colour background, fine texture, and two dark "gloves"
(ellipses) moving along smooth paths, with a skeleton-style render (left red, right green)
drawn around them. A matching "prediction" keeps the background, replaces the fine texture by
an independent one, moves the gloves a little off their paths and shifts the brightness: the
situation in which blurring a prediction raises PSNR and SSIM (the paper's sanity check).
"""

from __future__ import annotations

import cv2
import numpy as np

from dtwm_data import keys

from .io import GroundTruthClip


def _background(rng: np.random.Generator, hw: tuple[int, int]) -> np.ndarray:
    h, w = hw
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)  # (H, W) pixel grids
    img = np.zeros((h, w, 3))
    for c in range(3):
        for _ in range(3):
            fy, fx = rng.uniform(0.5, 3.0, size=2)
            phase = rng.uniform(0, 2 * np.pi)
            img[..., c] += 25.0 * np.sin(2 * np.pi * (fy * yy / h + fx * xx / w) + phase)
        img[..., c] += rng.uniform(110, 170)
    return img


def _texture(rng: np.random.Generator, hw: tuple[int, int], amplitude: float) -> np.ndarray:
    noise = rng.normal(0.0, 1.0, size=(hw[0], hw[1], 1)).astype(np.float32)
    fine = cv2.GaussianBlur(noise, (0, 0), 1.8)[..., None]  # (H, W, 1): texture a few px across
    return amplitude * fine / (fine.std() + 1e-6)


def _paths(rng: np.random.Generator, n: int, hw: tuple[int, int]) -> np.ndarray:
    """(n, 2, 2) (y, x) pixel centres of the two gloves, smooth in time."""
    h, w = hw
    t = np.linspace(0.0, 1.0, n)[:, None]
    starts = np.array([[0.6 * h, 0.3 * w], [0.6 * h, 0.7 * w]])
    velocity = rng.uniform(-0.25, 0.25, size=(2, 2)) * np.array([h, w])
    wobble = 0.04 * np.array([h, w]) * np.sin(2 * np.pi * t[..., None] * rng.uniform(0.5, 1.5, size=(2, 1)))
    return starts[None] + velocity[None] * t[..., None] + wobble  # (n, 2, 2)


def _draw(background, texture, centres, axes, brightness=0.0) -> np.ndarray:
    frames = []
    for c in centres:
        img = background + texture + brightness
        for hand in range(2):
            center = (int(round(c[hand, 1])), int(round(c[hand, 0])))
            cv2.ellipse(img, center, axes, 15.0, 0, 360, (30.0, 28.0, 32.0), -1)
        frames.append(np.clip(np.rint(img), 0, 255).astype(np.uint8))
    return np.stack(frames)


def _skeleton(centres: np.ndarray, hw: tuple[int, int], axes: tuple[int, int]) -> np.ndarray:
    render = np.zeros((len(centres), hw[0], hw[1], 3), dtype=np.uint8)
    for t, c in enumerate(centres):
        for hand, name in enumerate(keys.HANDS):
            y, x = c[hand]
            color = keys.HAND_COLORS[name]
            for angle in np.linspace(0, np.pi, 5):
                tip = (int(x + axes[0] * np.cos(angle)), int(y - axes[1] * np.sin(angle)))
                cv2.line(render[t], (int(x), int(y)), tip, color, 2)
    return render


def synthetic_pair(
    seed: int = 0,
    hw: tuple[int, int] = (keys.CACHE_H, keys.CACHE_W),
    num_frames: int = keys.CLIP_FRAMES,
    texture: float = 18.0,
    offset_px: float = 4.0,
    brightness: float = -6.0,
) -> tuple[GroundTruthClip, np.ndarray]:
    """A ground-truth clip (with skeleton render) and a plausible-but-wrong prediction of all
    ``num_frames`` frames (``(T, H, W, 3)`` uint8)."""
    rng = np.random.default_rng(seed)
    bg = _background(rng, hw)
    axes = (max(4, hw[1] // 14), max(3, hw[0] // 10))
    centres = _paths(rng, num_frames, hw)
    gt = _draw(bg, _texture(rng, hw, texture), centres, axes)
    jitter = np.cumsum(rng.normal(0.0, offset_px / 3.0, size=centres.shape), axis=0)
    pred = _draw(bg, _texture(rng, hw, texture), centres + jitter, axes, brightness)
    clip = GroundTruthClip(f"synthetic/{seed:04d}", gt, _skeleton(centres, hw, axes))
    return clip, pred

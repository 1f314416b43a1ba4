"""Forecasts that need no model, scored by ``dtwm eval --baseline NAME`` like any predictor.

A prediction that loses to holding the last observed frame is not a prediction, so every
experiment scores this floor on its own held-out clips, with the same scorer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dtwm_data import keys


@dataclass
class BaselinePrediction:
    frames: np.ndarray
    """(T, H, W, 3) uint8 frames K+1 .. K+T."""
    observed_k: int


class HeldFrame:
    """Frame K repeated for every predicted frame, at the window's own resolution (the best
    "no motion" forecast: nothing is lost to a model's codec or resolution)."""

    name = "held_frame"

    def __init__(self, horizon: int = keys.PREDICT_FRAMES):
        self.horizon = int(horizon)

    def predict(self, window, generator=None, out_hw: tuple[int, int] | None = None) -> BaselinePrediction:
        """``out_hw``: frame K resized to (H, W) first, as a model's frames at that size are."""
        frames = np.asarray(window.frames)
        k = len(frames) - 1  # the window ends at frame K
        held = frames[k]
        if out_hw is not None and tuple(out_hw) != held.shape[:2]:
            import cv2

            held = cv2.resize(held, (int(out_hw[1]), int(out_hw[0])), interpolation=cv2.INTER_AREA)
        return BaselinePrediction(np.repeat(held[None], self.horizon, axis=0), k)


BASELINES = {HeldFrame.name: HeldFrame}

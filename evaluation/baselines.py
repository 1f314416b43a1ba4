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

    def predict(self, window, generator=None) -> BaselinePrediction:
        frames = np.asarray(window.frames)
        k = len(frames) - 1  # the window ends at frame K
        return BaselinePrediction(np.repeat(frames[k:k + 1], self.horizon, axis=0), k)


BASELINES = {HeldFrame.name: HeldFrame}

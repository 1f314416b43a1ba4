"""A clip's observed frames as the window the predictor consumes (numpy only).

Evaluation, ``dtwm predict`` and the held-out check predict from a cached clip instead of a live
stream; this gives them the same ``ObservedWindow`` the node's ``StreamWindow`` builds.
"""

from __future__ import annotations

import numpy as np

from . import keys
from .observed_window import ObservedWindow


def window_from_clip(sample, observed_k: int = keys.OBSERVED_K) -> ObservedWindow:
    """The first K + 1 frames of a ``ClipSample`` as an ``ObservedWindow``: pressure NaN
    off-hand (the window's convention), nothing missing, the period from the stamps."""
    n = observed_k + 1
    pressure = np.asarray(sample.pressure[:n], dtype=np.float32).copy()
    pressure[:, ~np.asarray(sample.onhand, dtype=bool)] = np.nan
    stamps = np.asarray(sample.timestamps[:n], dtype=np.float64)
    period = float(np.median(np.diff(stamps))) if n > 1 else 1.0 / keys.FPS
    return ObservedWindow(
        frames=np.asarray(sample.video[:n]), pressure=pressure,
        pressure_missing=np.zeros((n, 2), dtype=bool), joints=np.asarray(sample.joints[:n]),
        joints_valid=np.asarray(sample.joints_valid[:n]), joints_missing=np.zeros((n, 2), dtype=bool),
        stamps=stamps, period=period, task=sample.instruction or sample.task,
    )

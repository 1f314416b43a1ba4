"""Prediction-horizon analysis (paper "Prediction horizon", appendix table "Scoring window").

The same predictions are scored over cumulative windows (the first 8, 16, 24 and 36 predicted
frames). The mean per frame within a block of predicted frames a+1..b is recovered from the
cumulative means as ``(b * mean_1..b - a * mean_1..a) / (b - a)``, indices counted over
predicted frames, so blocks need no separate scoring pass.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from dtwm_data import keys

HORIZONS = (8, 16, 24, 36)
CHUNK_PIXEL_FRAMES = keys.CHUNK_LATENTS * keys.TEMPORAL_GROUP  # 16 pixel frames per chunk
_ORDINAL = ("first", "second", "third", "fourth", "fifth")


def window_column(metric: str, n: int, full: int) -> str:
    """Score-file column of ``metric`` over the first ``n`` of ``full`` scored frames
    ('lpips' for the full window, 'lpips_w8' for the first eight)."""
    return metric if n == full else f"{metric}_w{n}"


def cumulative_means(per_frame: np.ndarray, horizons: Sequence[int]) -> dict[int, float]:
    """Mean of the first ``n`` per-frame values for each ``n`` in ``horizons`` (NaN-aware)."""
    v = np.asarray(per_frame, dtype=np.float64)
    out = {}
    for n in horizons:
        if not 1 <= n <= len(v):
            raise ValueError(f"horizon {n} outside 1..{len(v)}")
        head = v[:n]
        head = head[np.isfinite(head)]
        out[int(n)] = float(head.mean()) if len(head) else float("nan")
    return out


def block_means(cumulative: Mapping[int, float]) -> list[tuple[int, int, float]]:
    """Cumulative means ``{b: mean over predicted frames 1..b}`` -> per-block means
    ``[(a, b, mean over a+1..b)]`` for consecutive horizons, starting at a = 0."""
    horizons = sorted(cumulative)
    out, prev = [], 0
    for b in horizons:
        if prev == 0:
            out.append((0, b, float(cumulative[b])))
        else:
            a = prev
            out.append((a, b, (b * cumulative[b] - a * cumulative[a]) / (b - a)))
        prev = b
    return out


def frames_label(a: int, b: int, first_frame: int = keys.OBSERVE_FRAMES) -> str:
    """Predicted frames a+1..b as clip frame numbers: (0, 8) -> 'frames 13 to 20'."""
    return f"frames {first_frame + a} to {first_frame + b - 1}"


def chunk_label(a: int, b: int, first_frame: int = keys.OBSERVE_FRAMES) -> str:
    """Which sampling chunks predicted frames a+1..b fall in: '(first chunk)',
    '(second and third chunks)'. Chunks hold 16 pixel frames from the first predicted one."""
    first, last = a // CHUNK_PIXEL_FRAMES, (b - 1) // CHUNK_PIXEL_FRAMES
    names = [_ORDINAL[i] if i < len(_ORDINAL) else f"{i + 1}th" for i in range(first, last + 1)]
    if len(names) == 1:
        return f"({names[0]} chunk)"
    return f"({', '.join(names[:-1])} and {names[-1]} chunks)"

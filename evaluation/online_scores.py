"""Scores of one online forecast, the skill against holding frame K, and running figures.

The node's self-evaluation (``dtwm_eval.online``) and the offline benchmarks score with the
same estimators: ``dtwm_eval.metrics`` (PSNR, SSIM over full frames),
``dtwm_eval.hand_metrics.hand_iou`` (``hand_behaviour``'s silhouette IoU in a crop centred on
the ground-truth hand) and ``dtwm_eval.hand_tracks.hand_track_scores`` (``track_scores``'s
hand-position error from the frame-K position, per hand). A hand's figure is exactly what
offline scoring gives a clip holding only that hand.

**Sign convention.** ``skill = model - held`` for metrics where higher is better (PSNR, SSIM,
IoU) and ``held - model`` for the error in pixels (``hand_track_px``): a **positive skill means
the model beat holding frame K**, whatever the metric. A prediction *beats* the held frame on a
metric when its skill is > 0 (a tie is not a win).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Iterable

import numpy as np

from dtwm_data import keys

from .config import HandMetricConfig, TrackMetricConfig

FRAME_METRICS = ("psnr", "ssim")
HAND_METRICS = ("hand_iou", "hand_track_px")
LOWER_BETTER = {"hand_track_px"}
METRICS = FRAME_METRICS + tuple(f"{h}/{m}" for h in keys.HANDS for m in HAND_METRICS)
"""Names of one prediction's scores, in publishing order (per hand: ``<hand>/<metric>``)."""
GATE_METRICS = ("psnr",) + tuple(f"{h}/hand_track_px" for h in keys.HANDS)
"""The running skills ``planner_listener`` warns on (and a planner should gate on): whole-frame
PSNR, and per hand the position error, the region a planner acts on."""


def _only(valid: np.ndarray, hand: int) -> np.ndarray:
    """``valid`` (..., 2) with the other hand switched off."""
    out = np.zeros_like(np.asarray(valid, dtype=bool))
    out[..., hand] = np.asarray(valid, dtype=bool)[..., hand]
    return out


def forecast_scores(pred: np.ndarray, gt: np.ndarray, centroids: np.ndarray, valid: np.ndarray,
                    start: np.ndarray, start_valid: np.ndarray,
                    hand_cfg: HandMetricConfig | None = None,
                    track_cfg: TrackMetricConfig | None = None) -> dict[str, float]:
    """:data:`METRICS` of one forecast ``pred`` against ``gt``, both (T, H, W, 3) uint8 at the
    scored resolution; ``centroids`` (T, 2, 2) / ``valid`` (T, 2) the ground-truth hand
    locations (normalised y, x) of the scored frames, ``start`` (2, 2) / ``start_valid`` (2,)
    those of frame K. NaN where a figure is undefined (a hand absent at K, no silhouette)."""
    return forecast_scores_many([pred], gt, centroids, valid, start, start_valid, hand_cfg, track_cfg)[0]


def forecast_scores_many(preds, gt: np.ndarray, centroids: np.ndarray, valid: np.ndarray,
                         start: np.ndarray, start_valid: np.ndarray,
                         hand_cfg: HandMetricConfig | None = None,
                         track_cfg: TrackMetricConfig | None = None) -> list[dict[str, float]]:
    """:func:`forecast_scores` of each of ``preds`` (the forecast and the held frame) against
    the one ``gt``: its SSIM statistics, hand silhouettes and hand tracks are computed once."""
    from dtwm_data.pixel_metrics import psnr_frames, ssim_frames_many

    from .hand_metrics import hand_iou_many
    from .hand_tracks import hand_track_scores_many

    hand_cfg, track_cfg = hand_cfg or HandMetricConfig(), track_cfg or TrackMetricConfig()
    outs = []
    for pred in preds:
        psnr = psnr_frames(pred, gt)
        finite = psnr[np.isfinite(psnr)]
        outs.append({"psnr": float(finite.mean()) if len(finite) else float("inf")})
    for out, ssim in zip(outs, ssim_frames_many(preds, gt)):
        out["ssim"] = float(np.mean(ssim))
    tracks = hand_track_scores_many(preds, gt, start, start_valid, track_cfg)
    for h, hand in enumerate(keys.HANDS):
        ious = hand_iou_many(preds, gt, centroids, _only(valid, h), hand_cfg)
        for out, iou, track in zip(outs, ious, tracks):
            out[f"{hand}/hand_iou"] = iou
            out[f"{hand}/hand_track_px"] = track.get(h, {}).get("hand_track_px", float("nan"))
    return outs


def skill(model: dict[str, float], held: dict[str, float]) -> dict[str, float]:
    """Per metric the model's advantage over the held frame (positive = model better)."""
    out = {}
    for name in model:
        m, h = float(model[name]), float(held[name])
        diff = (h - m) if name.split("/")[-1] in LOWER_BETTER else (m - h)
        out[name] = diff if np.isfinite(diff) else float("nan")
    return out


@dataclass
class Scored:
    """One scored prediction."""

    t_k: float
    """Stamp of frame K (float seconds), the prediction's identity."""
    model: dict[str, float]
    """:data:`METRICS` of the model's frames."""
    held: dict[str, float]
    """:data:`METRICS` of frame K held for every predicted frame."""
    skill: dict[str, float]
    """:func:`skill` of the two (positive = model better)."""
    extra: dict[str, float] = field(default_factory=dict)
    """Figures the prediction came with (its sample spread), reported beside its scores."""
    hands_located: np.ndarray | None = None
    """(N + 1, 2) bool: frame K and each predicted frame with the hand's joints received and
    valid, i.e. where a ground-truth hand location was known to the scoring."""


@dataclass
class Figure:
    """Running figures of one metric over the recent window."""

    model: float
    held: float
    skill: float
    """Mean skill over the predictions where both scores are defined."""
    beat: float
    """Share of those predictions where the model beat the held frame (skill > 0)."""
    n: int
    """How many predictions the skill and the share are over."""


class RunningFigures:
    """The scored predictions of the last ``window_s`` seconds of stamp time, summarised.

    The window is in stamp time (``t_K``), ending at the newest scored prediction, so a replayed
    bag gives the same figures at any replay rate."""

    def __init__(self, window_s: float):
        self.window_s = float(window_s)
        self._items: deque[Scored] = deque()

    def add(self, item: Scored) -> None:
        self._items.append(item)
        newest = max(s.t_k for s in self._items)
        while self._items and self._items[0].t_k < newest - self.window_s:
            self._items.popleft()

    def clear(self) -> None:
        self._items.clear()

    def __len__(self) -> int:
        return len(self._items)

    def items(self) -> list[Scored]:
        return list(self._items)

    def summary(self) -> dict[str, Figure]:
        """``{metric: Figure}`` over the window (empty before the first scored prediction)."""
        return summarise(self._items) if self._items else {}


def _mean(values: Iterable[float]) -> float:
    v = np.asarray(list(values), dtype=np.float64)
    v = v[np.isfinite(v)]
    return float(v.mean()) if len(v) else float("nan")


def summarise(items: Iterable[Scored]) -> dict[str, Figure]:
    """:class:`Figure` per metric of ``items``: means of the defined values."""
    items = list(items)
    out = {}
    for name in METRICS:
        skills = np.array([s.skill.get(name, np.nan) for s in items], dtype=np.float64)
        both = np.isfinite(skills)
        out[name] = Figure(model=_mean(s.model.get(name, np.nan) for s in items),
                           held=_mean(s.held.get(name, np.nan) for s in items),
                           skill=float(skills[both].mean()) if both.any() else float("nan"),
                           beat=float((skills[both] > 0).mean()) if both.any() else float("nan"),
                           n=int(both.sum()))
    return out


def worse_than_held(summary: dict[str, Figure], min_n: int = 3,
                    metrics: Iterable[str] = GATE_METRICS) -> list[str]:
    """The gate metrics whose running skill is negative over at least ``min_n`` predictions."""
    return [m for m in metrics
            if m in summary and summary[m].n >= min_n and summary[m].skill < 0]

"""The predictor's input: one observed window of frames with their aligned tactile and joint
readings, as the node's :class:`~dtwm_data.window.StreamWindow` and
``dtwm_data.clip_window.window_from_clip`` make it. Pure numpy."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import keys
from .pressure_quality import PressureQuality


@dataclass
class ObservedWindow:
    """The observed frames and their aligned tactile and joint readings (T = observe_frames)."""

    frames: np.ndarray
    """(T, H, W, 3) uint8 RGB."""
    pressure: np.ndarray
    """(T, 2, 21, 21) float32, NaN off-hand, finite on-hand; no usable reading = zeros on-hand."""
    pressure_missing: np.ndarray
    """(T, 2) bool: no usable reading for the frame -- no message within the tolerance, or one
    rejected or from a dead glove (``pressure_quality`` says which)."""
    joints: np.ndarray
    """(T, 2, 21, 3) float32 camera frame, metres; NaN where undetected (after gap filling)."""
    joints_valid: np.ndarray
    """(T, 2) bool, after gap filling."""
    joints_missing: np.ndarray
    """(T, 2) bool: no joints message within the tolerance of the frame."""
    stamps: np.ndarray
    """(T,) float64 seconds; stamps[-1] is t_K."""
    period: float
    """Observed camera frame period, seconds."""
    task: str = ""
    """Task name or instruction (latest on ``task``, else the configured fallback)."""
    frames_held: np.ndarray | None = None
    """(T,) bool: the slot repeats the previous frame (camera frame dropped); None = none."""
    joints_detected: np.ndarray | None = None
    """(T, 2) bool validity before gap filling; None = same as ``joints_valid``."""
    pressure_quality: np.ndarray | None = None
    """(T, 2) uint8 :class:`~dtwm_data.pressure_quality.PressureQuality` per slot and hand;
    None = MISSING where ``pressure_missing``, else OK."""
    context: tuple[np.ndarray, ...] | None = None
    """C camera frames just before ``frames[0]``, each (H, W, 3) uint8 RGB, oldest first, one
    period apart (``WindowConfig.context_frames``; a gap or a held first slot ends it early);
    kept as the buffer's own arrays, not stacked; None = none."""

    def __post_init__(self):
        t = int(np.shape(self.stamps)[0])
        expect = {
            "frames": (t, None, None, 3), "pressure": (t, 2, keys.GRID_SIZE, keys.GRID_SIZE),
            "pressure_missing": (t, 2), "joints": (t, 2, keys.NUM_JOINTS, 3),
            "joints_valid": (t, 2), "joints_missing": (t, 2),
        }
        for name, shape in expect.items():
            got = np.shape(getattr(self, name))
            if len(got) != len(shape) or any(s is not None and s != g for s, g in zip(shape, got)):
                raise ValueError(f"ObservedWindow.{name} must have shape {shape}, got {got}")
        if self.frames_held is None:
            self.frames_held = np.zeros(t, dtype=bool)
        if self.joints_detected is None:
            self.joints_detected = np.asarray(self.joints_valid, dtype=bool).copy()
        if self.pressure_quality is None:
            self.pressure_quality = np.where(self.pressure_missing, np.uint8(PressureQuality.MISSING),
                                             np.uint8(PressureQuality.OK)).astype(np.uint8)
        elif np.shape(self.pressure_quality) != (t, 2):
            raise ValueError(f"ObservedWindow.pressure_quality must have shape {(t, 2)}, "
                             f"got {np.shape(self.pressure_quality)}")
        if self.context is not None:
            self.context = tuple(self.context)
            bad = [np.shape(f) for f in self.context if np.shape(f) != np.shape(self.frames)[1:]]
            if bad:
                raise ValueError(f"ObservedWindow.context frames must have shape {np.shape(self.frames)[1:]}, "
                                 f"got {bad[0]}")

    def hand_quality(self, hand: int) -> PressureQuality:
        """The worst pressure quality of hand ``hand`` (0 left, 1 right) over the window."""
        return PressureQuality(int(np.max(self.pressure_quality[:, hand])))

    def pressure_problems(self, hand: int) -> list[str]:
        """Human-readable counts of the hand's slots that were not OK, worst first, e.g.
        ``["dead glove (all on-hand cells NaN) in 4 of 13 frames"]``."""
        q = self.pressure_quality[:, hand]
        return [f"{PressureQuality(v).label} in {int((q == v).sum())} of {len(q)} frames"
                for v in sorted(set(q.tolist()) - {int(PressureQuality.OK)}, reverse=True)]

    @property
    def t_K(self) -> float:  # noqa: N802 - the paper's name
        """Stamp of the last observed frame, seconds."""
        return float(self.stamps[-1])

    def future_stamps(self, n: int = keys.PREDICT_FRAMES) -> np.ndarray:
        """(n,) float64 seconds ``t_K + i * period``, i = 1..n (see
        ``dtwm_msg_adapters.prediction.predicted_frame_stamps_ns`` for exact nanoseconds)."""
        return self.t_K + self.period * np.arange(1, n + 1)



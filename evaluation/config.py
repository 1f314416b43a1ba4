"""Typed settings of the evaluation protocol (paper appendix "Evaluation protocol").

Every number that the paper fixes is the default here; the numbers the paper leaves open (the
hand crop size, the darkness threshold of the glove silhouette, the optical-flow settings) are
fields with a documented choice, so a run's settings can be written next to its scores
(``to_json`` / ``from_json``: ``dtwm_data.config_base.ConfigBase``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from dtwm_data import keys
from dtwm_data.config_base import ConfigBase, above, at_least, check_fields, within


@dataclass
class HandMetricConfig(ConfigBase):
    """Settings of the hand-behaviour metrics (appendix "Hand-behavior metrics")."""

    crop_size: int = 96
    """Side, in pixels of the scored (320x432) frame, of the square crop centred on the
    ground-truth hand location in which the silhouette and the flow are measured. The paper
    does not give it; 96 px (30% of the frame height) holds a glove at arm's length."""
    dark_threshold: float = 64.0
    """Grey level (mean of the colour channels, 0..255) below which a crop pixel belongs to
    the dark glove silhouette."""
    flow_min_magnitude: float = 0.1
    """Pixels where either flow vector is shorter than this (px/frame) have no direction and
    are left out of the direction agreement."""
    farneback: dict = field(
        default_factory=lambda: {
            "pyr_scale": 0.5, "levels": 3, "winsize": 15, "iterations": 3,
            "poly_n": 5, "poly_sigma": 1.2, "flags": 0,
        }
    )
    """Arguments of ``cv2.calcOpticalFlowFarneback`` (OpenCV's documented defaults)."""

    def __post_init__(self):
        missing = {"pyr_scale", "levels", "winsize", "iterations", "poly_n", "poly_sigma"} - set(self.farneback)
        check_fields(self, {
            "crop_size": (self.crop_size >= 8, "must be >= 8 px"),
            **within(self, 0, 255, "dark_threshold", closed="neither"),
            **at_least(self, 0, "flow_min_magnitude"),
            "farneback": (not missing, f"lacks {sorted(missing)}"),
        })


@dataclass
class TrackMetricConfig(ConfigBase):
    """Settings of the metrics measured from the hand's frame-K position (``dtwm_eval.hand_tracks``).

    Both videos are followed by the same dark-glove tracker (``dtwm_data.hand_track``, the one
    the ROS node publishes), started at the ground-truth hand location of the last observed
    frame K; nothing after K from the ground truth positions the search."""

    crop_frac: float = 0.15
    """Half-size of the tracker's search window as a share of the frame height / width. With
    the node's 0.25 the window takes in other dark pixels (the other glove, shadows)."""
    dark_threshold: float = 40.0
    """Grey level below which a pixel is glove, for the tracker. Chosen against the ground-truth
    skeleton centroids of 30 held-out synthetic clips (58 hands, frames 13-48;
    ``experiments/studies/hand_track_check.py`` measures it): with 0.15 / 40 the tracked ground-truth hand stays
    within 5.7 px (median over hands; 90th percentile 6.3 px) of the skeleton centroid, with the
    node's 0.25 / 60-64 it drifts to 38 px; re-check it on gloves of another colour."""
    min_pixels: int = 8
    """Fewer dark pixels than this in the search window: the hand is lost in that frame and its
    position is held at the last estimate (at the start, the frame-K position), so a prediction
    that draws no hand scores as one that does not move it."""
    depart_px: float = 16.0
    """A hand has departed (retracted, for a hand that released) once it is farther than this
    from its frame-K position, in pixels of the scored frame (16 px = 5% of 320 rows)."""
    hold_frames: int = 3
    """...and stays farther for this many consecutive frames (or to the end of the window), so
    one noisy estimate is not an onset."""
    onset_tolerance: int = 4
    """Onsets of prediction and ground truth agree when they differ by at most this many frames
    (4 frames: one latent group, 133 ms at 30 Hz)."""

    def __post_init__(self):
        check_fields(self, {
            **within(self, 0, 1, "crop_frac", closed="right"),
            **within(self, 0, 255, "dark_threshold", closed="neither"),
            **at_least(self, 1, "min_pixels", "hold_frames"), **at_least(self, 0, "onset_tolerance"),
            **above(self, 0, "depart_px"),
        })


@dataclass
class ScoreConfig(ConfigBase):
    """What is scored for each clip and how (the paper's protocol unless stated)."""

    frame_start: int = keys.OBSERVE_FRAMES
    """First clip frame of the scored window (13: the first predicted frame)."""
    frame_stop: int = keys.CLIP_FRAMES
    """One past the last clip frame of the scored window (49: all 36 predicted frames)."""
    horizons: tuple[int, ...] = (8, 16, 24)
    """Cumulative sub-windows (first N scored frames) also written per clip, for the horizon
    analysis; the full window is the plain metric column."""
    score_hw: tuple[int, int] = (keys.CACHE_H, keys.CACHE_W)
    """Resolution at which frames are scored; predictions of another size (the model's
    384x512) are resized bilinearly to it."""
    hand_crop_margin: float = 0.25
    """LPIPS_hand: the skeleton box is enlarged by this share of its height and width on each side."""
    hand_crop_size: int = 128
    """LPIPS_hand: the enlarged crop is resized to this square side."""
    min_skeleton_pixels: int = keys.MIN_HAND_PIXELS
    """LPIPS_hand is undefined (NaN) when fewer skeleton pixels than this are drawn in the window."""
    lpips_batch: int = 12
    """Frames per LPIPS forward pass (memory bound, not a result-changing setting)."""
    hand: HandMetricConfig = field(default_factory=HandMetricConfig)
    """Hand-behaviour metric settings."""
    track: TrackMetricConfig = field(default_factory=TrackMetricConfig)
    """Settings of the metrics measured from the frame-K hand position (track error, release
    timing); they need the scored window to start after frame 0."""
    blur_sigmas: tuple[float, ...] = ()
    """Blur sanity check: Gaussian widths applied to the prediction (the paper: 1, 2, 3);
    empty = not computed."""
    photometric_probe: bool = False
    """Photometric probe: PSNR after matching each frame's mean/std to the ground truth, PSNR with
    both blurred, and the contrast/saturation/brightness differences in grey levels."""
    probe_blur_sigma: float = 2.0
    """Gaussian width with which the probe blurs prediction and ground truth alike."""

    def __post_init__(self):
        self.horizons = tuple(int(h) for h in self.horizons)
        self.blur_sigmas = tuple(float(s) for s in self.blur_sigmas)
        self.score_hw = tuple(int(v) for v in self.score_hw)
        if isinstance(self.hand, dict):
            self.hand = HandMetricConfig(**self.hand)
        if isinstance(self.track, dict):
            self.track = TrackMetricConfig(**self.track)
        n = self.frame_stop - self.frame_start
        check_fields(self, {
            "frame_stop": (0 <= self.frame_start < self.frame_stop <= keys.CLIP_FRAMES,
                           f"the scored window [frame_start, frame_stop) must lie within 0..{keys.CLIP_FRAMES}"),
            "horizons": (all(1 <= h < n for h in self.horizons),
                         f"must lie in 1..{n - 1} (window of {n} frames)"),
            "blur_sigmas": (all(s > 0 for s in self.blur_sigmas), "must be > 0"),
            **above(self, 0, "probe_blur_sigma"), **at_least(self, 0, "hand_crop_margin"),
            **at_least(self, 32, "hand_crop_size"), **at_least(self, 1, "lpips_batch"),
            "score_hw": (len(self.score_hw) == 2 and min(self.score_hw) >= 32, "must be (H, W) >= 32"),
        })

    @property
    def num_frames(self) -> int:
        return self.frame_stop - self.frame_start

    def save(self, path: str | Path) -> None:
        self.to_json(path)


def blur_tag(sigma: float) -> str:
    """Column tag of a blur width: 1.0 -> 'blur1', 1.5 -> 'blur1p5'."""
    return "blur" + (str(int(sigma)) if float(sigma).is_integer() else str(sigma).replace(".", "p"))

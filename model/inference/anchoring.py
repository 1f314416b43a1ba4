"""The motion forecast the transformer predicts on top of: one function for training and prediction.

Issue #26 / the model audit (shared/reviews/model-audit-2026-12-23.md, section 5): trained
beside the motion layer, the transformer never learned hand motion (205 clips against the hand
head's 94k windows) and was kept out of the hands by a guard, so none of the hand skill was its
own. With ``ModelConfig.anchor = 'motion'`` it starts from the motion layer's composite instead:

* :func:`motion_forecast` -- where each hand and the camera go (``dtwm_model.inference.motion``'s hand
  head and camera forecast) from the observed frames 0..K, joints and pressure of a window;
* :func:`composite` -- the layered frames of that forecast (frame K's hands moved whole, the
  background shifted and blurred by the camera forecast) with no transformer frames in them;
* :func:`motion_anchor` -- both, at the model resolution, plus each hand's forecast as numbers
  for the tactile pathway (:func:`hand_code`): what ``InputBuilder`` encodes as the reference
  latents of the predicted frames, in training (``encode_clip``, per clip and K) and at
  prediction (``Predictor``) alike, so the two cannot drift apart.

The output is then composite + dec(x0) - dec(reference) (``Predictor``); the x0_anchored output
layer starts at zero, so an untrained transformer returns the motion forecast exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from dtwm_data import keys
from dtwm_model.network.inputs import frames_to_tensor
from dtwm_model.network.tactile import HAND_CODE_FRAMES, HAND_CODE_SIZE

from .motion import (
    SPREAD_UNIT,
    MotionLayer,
    camera_forecast,
    grey,
    hand_masks,
    layered_frames,
    measure_grey,
    phase_shifts,
)

__all__ = ["HAND_CODE_FRAMES", "HAND_CODE_SIZE", "MotionForecast", "MotionAnchor", "motion_forecast",
           "composite", "hand_code", "motion_anchor", "past_shifts"]



@dataclass
class MotionForecast:
    """The motion layer's forecast of one window at one size."""

    video: torch.Tensor
    """(3, K+1, H, W) observed frames in [-1, 1] at the forecast's size."""
    masks: list[torch.Tensor]
    """Per hand (H, W) bool: its dark pixels at frame K (empty when not tracked)."""
    hands: torch.Tensor
    """(2, horizon, 2) normalised (dy, dx) move of each hand from frame K (zero: held)."""
    hand_error: torch.Tensor
    """(2, horizon) expected squared error of each move (0 without a spread head or a track)."""
    camera: torch.Tensor
    """(horizon, 2) normalised camera shift from frame K."""
    spread: torch.Tensor
    """(horizon, 2) the camera forecast's residual spread."""


@dataclass
class MotionAnchor:
    """What the input builder needs of the forecast: the composite and the hands' code."""

    frames: torch.Tensor
    """(3, N, H, W) composite of the frames after K, in [-1, 1] at the model resolution."""
    hands: torch.Tensor
    """(2, HAND_CODE_SIZE) :func:`hand_code`."""


def past_shifts(layer: MotionLayer, window, k: int, video: torch.Tensor) -> torch.Tensor:
    """(P, 2) shift of each frame before K relative to K, oldest first: the window's
    ``context`` (when it has one) and frames 0..K-1, measured at the layer's size.
    ``video``: frames 0..K already at the forecast's size (3, K+1, H, W)."""
    cfg = layer.cfg
    hw = tuple(video.shape[-2:])
    # a layer measuring at the predicted size (camera_measure_rows 0) reads the frames
    # already resized for the composition instead of resizing them again
    g = (measure_grey(np.asarray(window.frames)[: k + 1], cfg, hw) if cfg.camera_measure_rows
         else grey(video))
    context = getattr(window, "context", None)
    if context is not None and cfg.camera_context:  # grey each part: no copy of full frames
        g = torch.cat([measure_grey(context[-cfg.camera_context:], cfg, hw), g])
    want = min(len(g) - 1, cfg.camera_past + cfg.camera_context)
    return phase_shifts(g[len(g) - 1 - want:], want, range(want))


@torch.no_grad()
def motion_forecast(layer: MotionLayer, window, k: int, hw: tuple[int, int],
                    like: MotionForecast | None = None) -> MotionForecast:
    """The forecast of a window (frames, joints, joints_valid, pressure of frames 0..K, and
    optionally ``context``) at size ``hw``. ``like``: the same window's forecast at another size,
    whose hand and camera moves are reused when they do not depend on the size (a layer that
    measures the camera at fixed rows), so a second size costs only the resize and masks."""
    from dtwm_data.motion_features import hand_features, hand_tracks

    cfg = layer.cfg
    video = frames_to_tensor(np.asarray(window.frames)[: k + 1], hw)  # (3, K+1, H, W)
    cen, ok = hand_tracks(np.asarray(window.joints)[: k + 1], np.asarray(window.joints_valid)[: k + 1])
    masks = hand_masks(video[:, k], cen[k], ok[k], cfg)
    if like is not None and cfg.camera_measure_rows:
        return MotionForecast(video, masks, like.hands, like.hand_error, like.camera, like.spread)
    hands, error = torch.zeros(2, cfg.horizon, 2), torch.zeros(2, cfg.horizon)
    if k >= cfg.history - 1:  # fewer observed frames than the head reads: hands held
        for h in range(2):
            if ok[k, h]:
                x = torch.from_numpy(hand_features(cen, ok, np.asarray(window.joints),
                                                   np.asarray(window.pressure), k, h, cfg.history,
                                                   cfg.touch))[None]
                hands[h] = layer.hands.move(x)[0]
                if cfg.spread:
                    error[h] = layer.hands.expected_error(x)[0]
    forecast = camera_forecast(layer, past_shifts(layer, window, k, video))
    camera, spread = forecast if forecast is not None else (torch.zeros(cfg.horizon, 2),) * 2
    return MotionForecast(video, masks, hands, error, camera, spread)


def composite(layer: MotionLayer, fc: MotionForecast, k: int, num_frames: int,
              model_frames: torch.Tensor | None = None) -> torch.Tensor:
    """(3, num_frames, H, W) the layered frames K+1 .. K+num_frames of a forecast (frames beyond
    the layer's horizon repeat its last); ``model_frames`` (3, num_frames, H, W) blends a
    transformer's frames in away from the hands (the 'held' anchor's composition)."""
    pick = torch.clamp(torch.arange(num_frames), max=layer.cfg.horizon - 1)
    return layered_frames(fc.video, k, fc.masks, fc.hands[:, pick], fc.camera[pick], fc.spread[pick],
                          layer.cfg, model_frames)


def hand_code(fc: MotionForecast) -> torch.Tensor:
    """(2, HAND_CODE_SIZE) per hand: its predicted (dy, dx) and the root of its expected squared
    error at the last frame of each predicted group of 4, in units of SPREAD_UNIT (so the numbers
    sit near 1); zeros for a hand the head did not move."""
    last = torch.arange(keys.TEMPORAL_GROUP - 1, keys.PREDICT_FRAMES, keys.TEMPORAL_GROUP)
    last = torch.clamp(last, max=fc.hands.shape[1] - 1)
    move = fc.hands[:, last] / SPREAD_UNIT  # (2, 9, 2)
    spread = fc.hand_error[:, last].clamp_min(0).sqrt() / SPREAD_UNIT  # (2, 9)
    return torch.cat([move, spread[..., None]], dim=-1).reshape(2, HAND_CODE_SIZE).float()


def motion_anchor(layer: MotionLayer, window, k: int, hw: tuple[int, int], num_frames: int
                  ) -> tuple[MotionAnchor, MotionForecast]:
    """The anchor of one window at the model resolution ``hw``: the composite of its
    ``num_frames`` predicted frames and the hands' code, with the forecast it came from. The one
    function the input builder's training path (per clip and K) and the predictor call."""
    fc = motion_forecast(layer, window, k, hw)
    return MotionAnchor(frames=composite(layer, fc, k, num_frames), hands=hand_code(fc)), fc

"""What a multi-sample prediction adds to the outputs: the spread image and the position spread.

ROS-free (messages through a ``MessageTypes`` namespace). With ``num_samples`` S > 1 the
prediction loop keeps every sample (``PredictionResult.samples``); the first is what the node
publishes as *the* prediction. From all S (``dtwm_eval.spread``):

- ``dtwm/prediction_spread``: a ``mono8`` image at the model resolution, stamped ``t_K``, grey
  level = 2 x the per-pixel standard deviation over the samples (grey levels), averaged over
  the predicted frames;
- planner-message channels ``<hand>/position_spread_px`` on points 1..N: the RMS distance, in
  pixels of the published frames, of the samples' tracked hand positions from their mean (NaN
  where fewer than two samples see the hand, and on point 0);
- the per-prediction summary the self-evaluation reports beside the scores.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dtwm_data import keys
from dtwm_eval.spread import pixel_spread, position_spread, sample_tracks, spread_image, summary
from dtwm_msg_adapters import contract as C
from dtwm_msg_adapters.image import array_to_image

CHANNEL = "position_spread_px"


@dataclass
class SpreadOutputs:
    channels: dict[str, np.ndarray] = field(default_factory=dict)
    """Planner-message extra channels, name -> (N + 1,) float64."""
    image: Any = None
    """sensor_msgs/Image mono8 stamped t_K, or None with one sample."""
    summary: dict[str, float] = field(default_factory=dict)
    """``dtwm_eval.spread.summary`` of the samples (empty with one sample)."""


def spread_outputs(samples: np.ndarray | None, start: np.ndarray, start_valid: np.ndarray,
                   stamp: Any, types, frame_id: str = C.CAMERA_FRAME_ID) -> SpreadOutputs:
    """From ``samples`` (S, N, H, W, 3) uint8 (None: one sample, nothing added) and the
    tracker's start at t_K (as for the published hand track)."""
    if samples is None or len(samples) < 2:
        return SpreadOutputs()
    cen, vis = sample_tracks(samples, start, start_valid)  # (S, N, 2, 2), (S, N, 2)
    pos = position_spread(cen, vis, samples.shape[2:4])  # (N, 2)
    channels = {f"{hand}/{CHANNEL}": np.concatenate([[np.nan], pos[:, h]])
                for h, hand in enumerate(keys.HANDS)}
    image = array_to_image(spread_image(pixel_spread(samples)), "mono8", types=types,
                           stamp=stamp, frame_id=frame_id)
    return SpreadOutputs(channels=channels, image=image, summary=summary(samples, cen, vis))

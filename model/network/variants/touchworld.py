"""TouchWorld: the grids drawn as panels into the hand-skeleton video."""

from __future__ import annotations

import numpy as np

from dtwm_data.tactile_edits import draw_tactile_panels

from .control import ControlPathway
from .registry import register_pathway


@register_pathway("touchworld")
class TouchWorldPathway(ControlPathway):
    """The control (zeroed reading in the residual pathway) plus the grids drawn as panels in
    the skeleton stream, which reaches the model through the widened patch embedding."""

    @staticmethod
    def edit_skeleton_video(video: np.ndarray, pressure: np.ndarray,
                            observed_k: int) -> np.ndarray:
        return draw_tactile_panels(video, pressure, observed_k)

"""The size a prediction is asked for: the node's ``frames_size`` parameter, ``dtwm eval``'s
and ``dtwm predict``'s ``--frames-size`` resolved against a predictor, in one place.

Imports no torch, so the node's model thread and the evaluation resolve the spec without
loading the model's modules (``Predictor.publish_hw`` is the predictor's side of it).
"""

from __future__ import annotations

from dtwm_data.frame_size import frames_hw

__all__ = ["output_hw"]


def output_hw(predictor, frames_size: str, camera_hw: tuple[int, int]) -> tuple[int, int] | None:
    """The ``out_hw`` to ask ``predictor`` for under a ``frames_size`` spec
    (``dtwm_data.frame_size``: "checkpoint" | "model" | "camera" | "HxW") when the observed
    frames are ``camera_hw``; None: the model resolution. The one place the node, ``dtwm eval``
    and ``dtwm predict`` resolve the spec; a predictor without ``publish_hw`` (a stand-in with
    one size) resolves "checkpoint" to the model resolution."""
    return frames_hw(frames_size, tuple(camera_hw), getattr(predictor, "publish_hw", None))

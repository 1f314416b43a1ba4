"""The size predicted frames are returned at: one spec for the node's ``frames_size`` parameter
and ``dtwm predict --frames-size``.

``checkpoint`` (the size the checkpoint names, ``SamplerConfig.publish_size``; the model
resolution when it names none), ``model`` (the model resolution), ``camera`` (the observed
frames' own size) or ``HxW``. Above the model resolution an anchored model returns frame K at
that size plus its upsampled change and motion.
"""

from __future__ import annotations

import re

HW_PATTERN = r"[1-9][0-9]{1,3}x[1-9][0-9]{1,3}"
"""Rows x columns, e.g. 144x192."""
FRAMES_SIZE_PATTERN = r"checkpoint|model|camera|" + HW_PATTERN
"""What a frames-size spec may be (see the module docstring)."""


def parse_hw(text: str) -> tuple[int, int]:
    """"HxW" (:data:`HW_PATTERN`) -> (H, W)."""
    if not re.fullmatch(HW_PATTERN, str(text)):
        raise ValueError(f"size {text!r}: expected HxW (e.g. 144x192)")
    h, w = text.split("x")
    return int(h), int(w)


def frames_hw(frames_size: str, camera_hw: tuple[int, int],
              checkpoint_hw: tuple[int, int] | None = None) -> tuple[int, int] | None:
    """The size a spec asks of the predictor: None for the model resolution, ``checkpoint_hw``
    (the predictor's ``publish_hw``) for "checkpoint", ``camera_hw`` for "camera", else its
    "HxW". A spec outside :data:`FRAMES_SIZE_PATTERN` is a ValueError naming it."""
    if not re.fullmatch(FRAMES_SIZE_PATTERN, str(frames_size)):
        raise ValueError(f"frames size {frames_size!r}: expected checkpoint, model, camera or HxW (e.g. 144x192)")
    if frames_size == "model":
        return None
    if frames_size == "checkpoint":
        return None if checkpoint_hw is None else tuple(checkpoint_hw)
    if frames_size == "camera":
        return tuple(camera_hw)
    return parse_hw(frames_size)

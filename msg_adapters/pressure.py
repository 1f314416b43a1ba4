"""Glove pressure raster (``sensor_msgs/Image``, 32FC1, 21x21) <-> the corpus grid.

The message is exactly one frame of the corpus's ``*_pressure_grid``: float32 values in [0, 1]
on the on-hand cells, NaN on the off-hand cells, row-major (row 0 = top of the raster), with
``header.frame_id`` the glove's frame (``C.PRESSURE_FRAME_ID``). The float bits go through
unchanged in both directions (NaN payloads included), so a bag round trip is byte-identical.

Values are not judged here: a raster with +-inf, 1e30 or an all-NaN hand decodes as it is, and
``dtwm_data.window.StreamWindow.add_pressure`` classifies it (``dtwm_data.pressure_quality``:
clip, repair, reject or dead glove, each counted) -- the one place that knows the on-hand map.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dtwm_data import keys

from . import contract as C
from .image import array_to_image, image_to_array
from .types import MessageError, MessageTypes

GRID_SHAPE = (keys.GRID_SIZE, keys.GRID_SIZE)


def raster_to_grid(msg: Any, copy: bool = True) -> np.ndarray:
    """A pressure raster -> (21, 21) float32 grid (native byte order, NaN off-hand).

    Raises:
        MessageError: encoding not 32FC1, size not 21x21, or a bad step / data length.
    """
    if str(msg.encoding) != C.PRESSURE_ENCODING:
        raise MessageError(
            "Image.encoding",
            f"{str(msg.encoding)!r} != {C.PRESSURE_ENCODING!r} (pressure raster)",
        )
    for field, value in (("height", msg.height), ("width", msg.width)):
        if int(value) != keys.GRID_SIZE:
            raise MessageError(
                f"Image.{field}",
                f"{int(value)} != {keys.GRID_SIZE} (the pressure raster is "
                f"{keys.GRID_SIZE}x{keys.GRID_SIZE}, got {int(msg.height)}x{int(msg.width)})",
            )
    return image_to_array(msg, copy=copy)


def grid_to_raster(grid: np.ndarray, hand: str, *, types: MessageTypes, stamp: Any = 0.0,
                   frame_id: str | None = None, bigendian: bool | None = None):
    """A (21, 21) grid of ``hand`` -> pressure raster Image (32FC1, no row padding).

    ``frame_id`` defaults to the glove's frame ``C.PRESSURE_FRAME_ID[hand]``; ``bigendian``
    None writes this machine's byte order.
    """
    if hand not in keys.HANDS:
        raise ValueError(f"hand must be one of {keys.HANDS}, got {hand!r}")
    grid = np.asarray(grid)
    if grid.shape != GRID_SHAPE:
        raise ValueError(f"{hand} pressure grid must be {GRID_SHAPE}, got {grid.shape}")
    if grid.dtype != np.float32:
        grid = grid.astype(np.float32)
    return array_to_image(
        grid,
        C.PRESSURE_ENCODING,
        types=types,
        stamp=stamp,
        frame_id=C.PRESSURE_FRAME_ID[hand] if frame_id is None else frame_id,
        bigendian=bigendian,
    )

"""The corpus authors' cell -> raw-channel maps of the two gloves, shipped as package data."""

from __future__ import annotations

import json
from functools import lru_cache
from importlib import resources

import numpy as np

from . import keys


@lru_cache(maxsize=None)
def cell_map(hand: str) -> dict[tuple[int, int], int]:
    """``{(row, col): raw_channel}`` for the 217 on-hand cells of ``hand`` ('left'/'right')."""
    if hand not in keys.HANDS:
        raise ValueError(f"hand must be one of {keys.HANDS}, got {hand!r}")
    path = resources.files("dtwm_data") / "maps" / f"pressure_position_mapping_{hand}.json"
    raw = json.loads(path.read_text())
    out = {}
    for cell, channel in raw.items():
        row, col = (int(v) for v in cell.split(","))
        out[(row, col)] = int(channel)
    if len(out) != keys.ONHAND_CELLS:
        raise ValueError(f"{path}: expected {keys.ONHAND_CELLS} cells, found {len(out)}")
    return out


@lru_cache(maxsize=None)
def cell_channel_grid(hand: str) -> np.ndarray:
    """(21, 21) int array: the raw channel each cell shows, -1 off-hand. Read-only."""
    grid = np.full((keys.GRID_SIZE, keys.GRID_SIZE), -1, dtype=np.int64)
    for (row, col), channel in cell_map(hand).items():
        grid[row, col] = channel
    grid.setflags(write=False)
    return grid

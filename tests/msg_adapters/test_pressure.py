"""Pressure raster (32FC1 21x21, NaN off-hand) <-> the corpus grid."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from dtwm_data import keys
from dtwm_data.channels import layout
from dtwm_msg_adapters import contract as C
from dtwm_msg_adapters import pressure
from dtwm_msg_adapters.types import MessageError


def _grid(hand: str, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    grid = rng.random((21, 21), dtype=np.float32)
    grid[~layout(hand).onhand] = np.nan
    return grid


@pytest.mark.parametrize("bigendian", [None, True])
@pytest.mark.parametrize("hand", keys.HANDS)
def test_round_trip_is_byte_identical(types, wire, hand, bigendian):
    grid = _grid(hand)
    msg = pressure.grid_to_raster(grid, hand, types=types, stamp=1700000000.125,
                                  bigendian=bigendian)
    assert (msg.encoding, msg.height, msg.width, msg.step) == ("32FC1", 21, 21, 84)
    assert msg.header.frame_id == C.PRESSURE_FRAME_ID[hand]
    for decoded in [msg, *wire(msg)]:
        out = pressure.raster_to_grid(decoded)
        assert out.shape == (21, 21) and out.dtype == np.float32 and out.dtype.isnative
        assert out.tobytes() == grid.tobytes()
        assert np.isnan(out).sum() == 441 - keys.ONHAND_CELLS


def test_float64_grid_is_stored_as_float32(types):
    grid = _grid("left").astype(np.float64)
    out = pressure.raster_to_grid(pressure.grid_to_raster(grid, "left", types=types))
    np.testing.assert_array_equal(out, grid.astype(np.float32))


def _raster(**over):
    base = dict(height=21, width=21, encoding="32FC1", is_bigendian=0, step=84,
                data=bytes(21 * 84))
    return SimpleNamespace(**{**base, **over})


def test_wrong_size_names_the_field():
    with pytest.raises(MessageError, match=r"^Image\.height: 20 != 21 .*got 20x20"):
        pressure.raster_to_grid(_raster(height=20, width=20, step=80, data=bytes(1600)))
    with pytest.raises(MessageError, match=r"^Image\.width: 22 != 21"):
        pressure.raster_to_grid(_raster(width=22, step=88, data=bytes(21 * 88)))


def test_wrong_encoding_and_short_data():
    with pytest.raises(MessageError, match=r"^Image\.encoding: 'mono8' != '32FC1'"):
        pressure.raster_to_grid(_raster(encoding="mono8"))
    with pytest.raises(MessageError, match=r"^Image\.data: length 100 != height\*step = 1764"):
        pressure.raster_to_grid(_raster(data=bytes(100)))


def test_builder_rejects_wrong_shape_and_hand(types):
    with pytest.raises(ValueError, match=r"left pressure grid must be \(21, 21\)"):
        pressure.grid_to_raster(np.zeros((20, 20), np.float32), "left", types=types)
    with pytest.raises(ValueError, match="hand must be one of"):
        pressure.grid_to_raster(np.zeros((21, 21), np.float32), "middle", types=types)


def test_values_are_decoded_unjudged_for_the_window_to_classify(types):
    """The adapter passes +-inf, huge values and an all-NaN hand through bit for bit; the
    window (``dtwm_data.pressure_quality``) is where they are classified and counted."""
    from dtwm_data.window import StreamWindow

    grid = _grid("left")
    onhand = layout("left").onhand
    cells = [tuple(rc) for rc in np.argwhere(onhand)[:3]]
    grid[cells[0]], grid[cells[1]], grid[cells[2]] = np.inf, -np.inf, 1e30
    back = pressure.raster_to_grid(pressure.grid_to_raster(grid, "left", types=types))
    assert back.tobytes() == grid.tobytes()
    w = StreamWindow()
    w.add_pressure("left", 1.0, back)
    w.add_pressure("left", 2.0, np.full((21, 21), np.nan, np.float32))
    c = w.counters()
    assert c["pressure/left/nonfinite"] == 1 and c["pressure/left/out_of_range"] == 1
    assert c["pressure/left/dead"] == 1

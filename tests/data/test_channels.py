"""Deduplicated tactile channels, standardisation statistics and contact."""

from __future__ import annotations

import json
from collections import Counter

import numpy as np
import pytest

from dtwm_data import channels, keys, maps


# ----------------------------------------------------------------------------- layout
@pytest.mark.parametrize("hand,n,n_pressure", [("left", 138, 123), ("right", 147, 132)])
def test_channel_counts(hand, n, n_pressure):
    lay = channels.layout(hand)
    assert lay.num_channels == n == keys.NUM_CHANNELS[hand]
    assert int(lay.flexion.sum()) == 15
    assert lay.pressure_index.size == n_pressure
    assert int(lay.onhand.sum()) == 217
    assert int((lay.channel_of_cell < 0).sum()) == 441 - 217
    assert np.all(np.diff(lay.raw_index) > 0), "channels ordered by raw index"


@pytest.mark.parametrize("hand", keys.HANDS)
def test_representative_cell_is_first_row_major(hand):
    lay = channels.layout(hand)
    cell_map = maps.cell_map(hand)
    for k, raw in enumerate(lay.raw_index):
        users = sorted(c for c, r in cell_map.items() if r == raw)
        assert tuple(lay.cells[k]) == users[0]
        for row, col in users:
            assert lay.channel_of_cell[row, col] == k


@pytest.mark.parametrize(
    "hand,finger_raw,thumb_raw,thumb_idx",
    [("left", range(211, 223), range(208, 211), [93, 94, 95]),
     ("right", range(33, 45), range(45, 48), [42, 43, 44])],
)
def test_flexion_channels(hand, finger_raw, thumb_raw, thumb_idx):
    lay = channels.layout(hand)
    mult = channels.cell_multiplicity(hand)
    flex_raw = set(lay.raw_index[lay.flexion].tolist())
    assert flex_raw == set(finger_raw) | set(thumb_raw)
    fingers = np.isin(lay.raw_index, list(finger_raw))
    assert np.all(mult[fingers] == 5)
    rows_of = {}
    for (row, col), raw in maps.cell_map(hand).items():
        rows_of.setdefault(raw, []).append((row, col))
    for raw in finger_raw:
        assert all(7 <= r <= 11 for r, _ in rows_of[raw])
    assert np.flatnonzero(np.isin(lay.raw_index, list(thumb_raw))).tolist() == thumb_idx
    assert np.all(mult[thumb_idx] == 2)
    for raw in thumb_raw:
        assert {r for r, _ in rows_of[raw]} == {11, 12}
        assert all(17 <= c <= 19 for _, c in rows_of[raw])
    # Other two-cell channels (palm) stay pressure taxels.
    assert np.sum((mult == 2) & lay.pressure) == Counter(mult.tolist())[2] - 3


def test_layout_is_read_only_and_cached():
    lay = channels.layout("left")
    assert channels.layout("left") is lay
    with pytest.raises(ValueError):
        lay.cells[0, 0] = 3
    with pytest.raises(ValueError, match="hand"):
        channels.layout("middle")


# ------------------------------------------------------------------------- conversions
@pytest.mark.parametrize("hand", keys.HANDS)
def test_grid_channel_round_trip(hand):
    rng = np.random.default_rng(1)
    n = channels.layout(hand).num_channels
    values = rng.random((3, 4, n)).astype(np.float32)
    grid = channels.channels_to_grid(values, hand)
    assert grid.shape == (3, 4, 21, 21) and grid.dtype == np.float32
    onhand = channels.layout(hand).onhand
    assert np.all(np.isnan(grid[..., ~onhand])) and np.all(np.isfinite(grid[..., onhand]))
    np.testing.assert_array_equal(channels.grid_to_channels(grid, hand), values)
    zero_fill = channels.channels_to_grid(values, hand, fill=0.0)
    assert np.all(zero_fill[..., ~onhand] == 0)


@pytest.mark.parametrize("hand", keys.HANDS)
def test_grid_from_raw_matches_raw_channels(hand):
    """A grid painted from raw bytes through the map gives back exactly the raw channels."""
    rng = np.random.default_rng(2)
    raw = rng.integers(0, 136, size=(5, 256))
    cm = maps.cell_channel_grid(hand)
    grid = np.full((5, 21, 21), np.nan)
    grid[:, cm >= 0] = raw[:, cm[cm >= 0]]
    np.testing.assert_array_equal(channels.grid_to_channels(grid, hand),
                                  channels.raw_to_channels(raw, hand))
    back = channels.channels_to_grid(channels.raw_to_channels(raw, hand).astype(float), hand)
    np.testing.assert_array_equal(back, grid)


def test_grid_to_channels_nan_is_zero_and_shape_checked():
    grid = np.full((2, 21, 21), np.nan, dtype=np.float32)
    out = channels.grid_to_channels(grid, "right")
    assert out.shape == (2, 147) and np.all(out == 0)
    with pytest.raises(ValueError, match=r"\(21, 21\)"):
        channels.grid_to_channels(np.zeros((2, 20, 21)), "left")
    with pytest.raises(ValueError, match="147"):
        channels.channels_to_grid(np.zeros(138), "right")


def test_pressure_to_channels_and_onhand_mask():
    p = np.zeros((4, 2, 21, 21), dtype=np.float32)
    p[:, 1] = 0.5
    out = channels.pressure_to_channels(p)
    assert out["left"].shape == (4, 138) and np.all(out["left"] == 0)
    assert out["right"].shape == (4, 147) and np.all(out["right"] == 0.5)
    mask = channels.onhand_mask()
    assert mask.shape == (2, 21, 21) and mask.sum() == 2 * 217
    for i, h in enumerate(keys.HANDS):
        np.testing.assert_array_equal(mask[i], channels.layout(h).onhand)


# ---------------------------------------------------------------------- standardisation
def _random_pressure(rng, frames):
    p = np.full((frames, 2, 21, 21), np.nan, dtype=np.float32)
    for i, h in enumerate(keys.HANDS):
        vals = rng.random((frames, channels.layout(h).num_channels)).astype(np.float32)
        vals[:, 0] = 0.25  # a constant channel
        p[:, i] = channels.channels_to_grid(vals, h)
    return p


def test_compute_stats_matches_batch_and_floors_constant_channels():
    rng = np.random.default_rng(3)
    batches = [_random_pressure(rng, n) for n in (7, 1, 30)]
    stats = channels.compute_channel_stats(iter(batches))
    allp = np.concatenate(batches)
    for i, h in enumerate(keys.HANDS):
        vals = channels.grid_to_channels(allp[:, i], h).astype(np.float64)
        np.testing.assert_allclose(stats.mean[h], vals.mean(0), rtol=1e-12, atol=1e-12)
        expect_std = np.maximum(vals.std(0), 1e-3)
        np.testing.assert_allclose(stats.std[h], expect_std, rtol=1e-9, atol=1e-12)
        assert stats.std[h][0] == pytest.approx(1e-3)
        assert stats.count[h] == 38
        assert stats.num_floored(h) == 1


def test_standardize_clips_to_eight():
    n = {h: channels.layout(h).num_channels for h in keys.HANDS}
    stats = channels.ChannelStats(mean={h: np.full(n[h], 0.1) for h in keys.HANDS},
                                  std={h: np.zeros(n[h]) for h in keys.HANDS})
    assert np.all(stats.std["left"] == 1e-3)
    z = stats.standardize(np.array([[0.1, 0.1005, 0.2, -1.0] + [0.1] * (n["left"] - 4)]), "left")
    assert z.dtype == np.float32
    np.testing.assert_allclose(z[0, :4], [0.0, 0.5, 8.0, -8.0], atol=1e-4)
    back = stats.destandardize(z, "left")
    np.testing.assert_allclose(back[0, :2], [0.1, 0.1005], atol=1e-6)
    zp = stats.standardize_pressure(np.full((3, 2, 21, 21), 0.1, dtype=np.float32))
    assert zp["right"].shape == (3, 147) and np.allclose(zp["right"], 0, atol=1e-5)


def test_stats_save_load_round_trip(tmp_path):
    rng = np.random.default_rng(4)
    stats = channels.compute_channel_stats([_random_pressure(rng, 12)])
    path = stats.save(tmp_path / "sub" / keys.CHANNEL_STATS_FILE)
    doc = json.loads(path.read_text())
    assert set(doc["hands"]) == {"left", "right"}
    assert doc["hands"]["left"]["count"] == 12 and doc["hands"]["right"]["num_channels"] == 147
    loaded = channels.ChannelStats.load(path)
    for h in keys.HANDS:
        np.testing.assert_array_equal(loaded.mean[h], stats.mean[h])
        np.testing.assert_array_equal(loaded.std[h], stats.std[h])
    assert loaded.count == stats.count


def test_stats_load_errors_name_file_and_field(tmp_path):
    rng = np.random.default_rng(5)
    stats = channels.compute_channel_stats([_random_pressure(rng, 3)])
    doc = stats.to_dict()
    doc["hands"]["right"]["raw_index"] = doc["hands"]["left"]["raw_index"]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"bad\.json.*hands\.right\.raw_index"):
        channels.ChannelStats.load(bad)
    doc = stats.to_dict()
    doc["hands"]["left"]["std"] = doc["hands"]["left"]["std"][:-1]
    bad.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"bad\.json.*std"):
        channels.ChannelStats.load(bad)
    doc = {**stats.to_dict(), "format": "dtwm_clip_cache"}
    bad.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"bad\.json.*'format'"):
        channels.ChannelStats.load(bad)
    with pytest.raises(FileNotFoundError, match="missing.json"):
        channels.ChannelStats.load(tmp_path / "missing.json")
    with pytest.raises(ValueError, match="no frames"):
        channels.compute_channel_stats([])


# ------------------------------------------------------------------------------ contact
def _grid_with_taxels(hand, values, taxels, flex_value=0.0, dtype=np.float32):
    lay = channels.layout(hand)
    ch = np.zeros(lay.num_channels)
    ch[lay.flexion_index] = flex_value
    ch[lay.pressure_index[taxels]] = values
    return channels.channels_to_grid(ch.astype(dtype), hand)


@pytest.mark.parametrize("hand", keys.HANDS)
def test_contact_threshold_edges(hand):
    n_tax = channels.layout(hand).pressure_index.size
    needed = int(np.floor(0.02 * n_tax)) + 1  # smallest count whose share exceeds 2 %
    below = hand_contact_of(hand, [0.9] * (needed - 1))
    at = hand_contact_of(hand, [0.9] * needed)
    assert not below.in_contact and at.in_contact
    assert at.contact_area == pytest.approx(needed / n_tax)
    # Exactly the threshold is not pressed (float32 grid: compared in its own precision).
    exact = hand_contact_of(hand, [0.05] * (needed + 2))
    assert exact.contact_area == 0 and not exact.in_contact
    assert hand_contact_of(hand, [0.0501] * needed).in_contact
    # Flexion channels never count, however bent the fingers.
    flex = channels.hand_contact(_grid_with_taxels(hand, [], [], flex_value=1.0), hand)
    assert flex.force == 0 and not flex.in_contact and np.all(np.isnan(flex.cop))


def hand_contact_of(hand, values):
    return channels.hand_contact(_grid_with_taxels(hand, values, list(range(len(values)))), hand)


def test_force_and_centre_of_pressure():
    lay = channels.layout("left")
    cells = lay.cells[lay.pressure_index]
    one = channels.hand_contact(_grid_with_taxels("left", [0.4], [10]), "left")
    np.testing.assert_allclose(one.cop, cells[10])
    assert one.force == pytest.approx(0.4, rel=1e-6)
    two = channels.hand_contact(_grid_with_taxels("left", [0.3, 0.1], [10, 20]), "left")
    np.testing.assert_allclose(two.cop, (0.75 * cells[10] + 0.25 * cells[20]), rtol=1e-6)
    assert two.force == pytest.approx(0.4, rel=1e-6)


def test_contact_vectorised_over_leading_dims():
    rng = np.random.default_rng(6)
    p = _random_pressure(rng, 6).reshape(2, 3, 2, 21, 21) * 0.1
    both = channels.pressure_contact(p)
    assert both.force.shape == (2, 3, 2) and both.cop.shape == (2, 3, 2, 2)
    for i, h in enumerate(keys.HANDS):
        single = channels.hand_contact(p[1, 2, i], h)
        assert both.force[1, 2, i] == pytest.approx(single.force)
        assert both.in_contact[1, 2, i] == single.in_contact
        np.testing.assert_allclose(both.cop[1, 2, i], single.cop)

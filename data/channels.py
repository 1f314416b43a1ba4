"""Tactile channels: the gloves' deduplicated raw channels, standardisation and contact.

The 21x21 grid is a hand-shaped raster, not the sensor topology: each of its 217 on-hand cells
shows one of the glove's 256 raw channels, and up to five cells show the same one. Removing the
duplicates leaves 138 channels (left) and 147 (right), ordered by raw index, each represented by
the first cell (row-major) that shows it (paper, appendix "Tactile sensor layout"). Fifteen of
them per hand are finger-flexion sensors; the rest are pressure taxels, and only those count for
contact and force (appendix "Contact and force dynamics").

Everything here is vectorised over leading dimensions: a grid is ``(..., 21, 21)``, a channel
vector ``(..., N)``.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Iterable

import numpy as np

from . import keys, maps
from .jsondoc import FormatDocument

STATS_FORMAT = "dtwm_channel_stats"
STATS_VERSION = 1

# Flexion channels as FORMAT.md and the paper identify them: five-cell finger sensors painted on
# rows 7-11, and two-cell thumb sensors on rows 11-12 of the thumb block (columns 17-19).
_FINGER_FLEX_ROWS = (7, 11)
_FINGER_FLEX_CELLS = 5
_THUMB_FLEX_ROWS = (11, 12)
_THUMB_FLEX_COLS = (17, 19)
_THUMB_FLEX_CELLS = 2


@dataclass(frozen=True)
class ChannelLayout:
    """One hand's deduplicated channels. All arrays are read-only."""

    hand: str
    """'left' or 'right'."""
    raw_index: np.ndarray
    """(N,) int64 raw glove channel of each deduplicated channel, ascending."""
    cells: np.ndarray
    """(N, 2) int64 (row, col) of the first cell, row-major, that shows each channel."""
    flexion: np.ndarray
    """(N,) bool, True for the 15 finger-flexion channels."""
    onhand: np.ndarray
    """(21, 21) bool, True on the 217 cells that lie on the hand."""
    channel_of_cell: np.ndarray
    """(21, 21) int64 deduplicated channel each cell shows, -1 off-hand."""

    @property
    def num_channels(self) -> int:
        return int(self.raw_index.shape[0])

    @property
    def pressure(self) -> np.ndarray:
        """(N,) bool, True for pressure taxels (everything that is not flexion)."""
        return ~self.flexion

    @property
    def pressure_index(self) -> np.ndarray:
        """Indices of the pressure taxels in channel order."""
        return np.flatnonzero(~self.flexion)

    @property
    def flexion_index(self) -> np.ndarray:
        """Indices of the flexion channels in channel order."""
        return np.flatnonzero(self.flexion)


def _check_hand(hand: str) -> None:
    if hand not in keys.HANDS:
        raise ValueError(f"hand must be one of {keys.HANDS}, got {hand!r}")


def _is_flexion(cells: list[tuple[int, int]]) -> bool:
    rows = [r for r, _ in cells]
    cols = [c for _, c in cells]
    lo, hi = _FINGER_FLEX_ROWS
    if len(cells) == _FINGER_FLEX_CELLS and all(lo <= r <= hi for r in rows):
        return True
    t_lo, t_hi = _THUMB_FLEX_ROWS
    c_lo, c_hi = _THUMB_FLEX_COLS
    return (
        len(cells) == _THUMB_FLEX_CELLS
        and sorted(rows) == [t_lo, t_hi]
        and all(c_lo <= c <= c_hi for c in cols)
        and len(set(cols)) == 1
    )


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@lru_cache(maxsize=None)
def layout(hand: str) -> ChannelLayout:
    """The deduplicated channel layout of ``hand`` built from the corpus maps (cached)."""
    _check_hand(hand)
    cell_map = maps.cell_map(hand)
    cells_of: dict[int, list[tuple[int, int]]] = {}
    for cell in sorted(cell_map):  # row-major, so the first cell listed is the representative
        cells_of.setdefault(cell_map[cell], []).append(cell)
    raw_index = np.array(sorted(cells_of), dtype=np.int64)
    cells = np.array([cells_of[r][0] for r in raw_index], dtype=np.int64)
    flexion = np.array([_is_flexion(cells_of[r]) for r in raw_index], dtype=bool)
    onhand = np.zeros((keys.GRID_SIZE, keys.GRID_SIZE), dtype=bool)
    channel_of_cell = np.full((keys.GRID_SIZE, keys.GRID_SIZE), -1, dtype=np.int64)
    for k, r in enumerate(raw_index):
        for row, col in cells_of[r]:
            onhand[row, col] = True
            channel_of_cell[row, col] = k
    n = len(raw_index)
    if n != keys.NUM_CHANNELS[hand] or int(flexion.sum()) != keys.NUM_FLEXION:
        raise ValueError(
            f"{hand} glove map gives {n} channels / {int(flexion.sum())} flexion; expected "
            f"{keys.NUM_CHANNELS[hand]} / {keys.NUM_FLEXION}"
        )
    return ChannelLayout(
        hand=hand,
        raw_index=_readonly(raw_index),
        cells=_readonly(cells),
        flexion=_readonly(flexion),
        onhand=_readonly(onhand),
        channel_of_cell=_readonly(channel_of_cell),
    )


def onhand_mask() -> np.ndarray:
    """(2, 21, 21) bool on-hand mask, hands in ``keys.HANDS`` order (the clip cache's mask)."""
    return np.stack([layout(h).onhand for h in keys.HANDS])


def cell_multiplicity(hand: str) -> np.ndarray:
    """(N,) int number of grid cells that show each channel (1..5)."""
    counts = Counter(maps.cell_map(hand).values())
    return np.array([counts[int(r)] for r in layout(hand).raw_index], dtype=np.int64)


# ------------------------------------------------------------------------ conversions
def _check_grid(grid: np.ndarray, what: str = "grid") -> None:
    if grid.shape[-2:] != (keys.GRID_SIZE, keys.GRID_SIZE):
        raise ValueError(f"{what} must end in (21, 21), got shape {grid.shape}")


def _float(a) -> np.ndarray:
    a = np.asarray(a)
    return a if np.issubdtype(a.dtype, np.floating) else a.astype(np.float32)


def grid_to_channels(grid: np.ndarray, hand: str) -> np.ndarray:
    """(..., 21, 21) grid -> (..., N) channel values read at the representative cells.

    NaN (an undefined reading) becomes 0, as the loader does for off-hand cells. Float dtypes
    are kept; anything else becomes float32.
    """
    grid = _float(grid)
    _check_grid(grid)
    lay = layout(hand)
    values = grid[..., lay.cells[:, 0], lay.cells[:, 1]]  # (..., N)
    return np.where(np.isnan(values), values.dtype.type(0), values)


def channels_to_grid(values: np.ndarray, hand: str, fill: float = np.nan) -> np.ndarray:
    """(..., N) channel values -> (..., 21, 21) grid; every cell showing a channel gets its value.

    Off-hand cells get ``fill`` (NaN, as in the corpus grids, or 0 as in the clip cache).
    """
    values = _float(values)
    lay = layout(hand)
    if values.shape[-1] != lay.num_channels:
        raise ValueError(f"{hand} values must end in {lay.num_channels}, got {values.shape}")
    grid = np.full(values.shape[:-1] + lay.onhand.shape, fill, dtype=values.dtype)
    rows, cols = np.nonzero(lay.onhand)
    grid[..., rows, cols] = values[..., lay.channel_of_cell[rows, cols]]
    return grid


def raw_to_channels(raw: np.ndarray, hand: str) -> np.ndarray:
    """(..., 256) raw glove vector -> (..., N) deduplicated channels (same dtype)."""
    raw = np.asarray(raw)
    if raw.shape[-1] != keys.RAW_CHANNELS:
        raise ValueError(f"raw vector must end in {keys.RAW_CHANNELS}, got {raw.shape}")
    return raw[..., layout(hand).raw_index]


def pressure_to_channels(pressure: np.ndarray) -> dict[str, np.ndarray]:
    """(..., 2, 21, 21) two-hand pressure -> {hand: (..., N_hand)} (NaN -> 0)."""
    pressure = np.asarray(pressure)
    if pressure.shape[-3:] != (2, keys.GRID_SIZE, keys.GRID_SIZE):
        raise ValueError(f"pressure must end in (2, 21, 21), got shape {pressure.shape}")
    return {h: grid_to_channels(pressure[..., i, :, :], h) for i, h in enumerate(keys.HANDS)}


# ---------------------------------------------------------------------- standardisation
@dataclass
class ChannelStats(FormatDocument):
    """Per-channel mean and standard deviation of each hand, over training frames.

    ``std`` is stored already floored at ``std_floor``, so constant channels stay at the floor.
    ``save`` / ``load`` write and read it as JSON (with counts, raw indices and hands).
    """

    DOC_FORMAT = STATS_FORMAT
    DOC_NAME = "channel statistics"
    DOC_HINT = "write them with `dtwm stats`"

    mean: dict[str, np.ndarray]
    """hand -> (N,) float64 mean in the [0, 1] grid space."""
    std: dict[str, np.ndarray]
    """hand -> (N,) float64 standard deviation (population), floored at ``std_floor``."""
    count: dict[str, int] = field(default_factory=dict)
    """hand -> number of frames the statistics were computed over."""
    std_floor: float = keys.STD_FLOOR
    """Lower bound of the standard deviation."""
    clip: float = keys.STANDARDIZED_CLIP
    """Standardised values are clipped to [-clip, clip]."""

    def __post_init__(self):
        if not (self.std_floor > 0 and self.clip > 0):
            raise ValueError(f"std_floor and clip must be > 0, got {self.std_floor}, {self.clip}")
        self.mean, self.std, self.count = dict(self.mean), dict(self.std), dict(self.count)
        for hand in keys.HANDS:
            n = layout(hand).num_channels
            for name, table in (("mean", self.mean), ("std", self.std)):
                if hand not in table:
                    raise ValueError(f"ChannelStats.{name} lacks the {hand} hand")
                arr = np.asarray(table[hand], dtype=np.float64)
                if arr.shape != (n,) or not np.all(np.isfinite(arr)):
                    raise ValueError(
                        f"ChannelStats.{name}[{hand}] must be {n} finite values, got {arr.shape}"
                    )
                table[hand] = arr.copy()
            self.std[hand] = np.maximum(self.std[hand], self.std_floor)
            self.count.setdefault(hand, 0)

    def standardize(self, values: np.ndarray, hand: str) -> np.ndarray:
        """(..., N) channel values -> float32 ``clip((v - mean) / std, -clip, clip)``."""
        values = np.asarray(values, dtype=np.float64)
        z = (values - self.mean[hand]) / self.std[hand]
        return np.clip(z, -self.clip, self.clip).astype(np.float32)

    def destandardize(self, z: np.ndarray, hand: str) -> np.ndarray:
        """Inverse of :meth:`standardize` (exact for values that were not clipped)."""
        z = np.asarray(z, dtype=np.float64)
        return (z * self.std[hand] + self.mean[hand]).astype(np.float32)

    def standardize_pressure(self, pressure: np.ndarray) -> dict[str, np.ndarray]:
        """(..., 2, 21, 21) pressure grids -> {hand: (..., N_hand) standardised float32}."""
        return {h: self.standardize(v, h) for h, v in pressure_to_channels(pressure).items()}

    def num_floored(self, hand: str) -> int:
        """How many of ``hand``'s channels sit at the std floor (constant in the data)."""
        return int(np.sum(self.std[hand] <= self.std_floor))

    def to_dict(self) -> dict:
        hands = {}
        for hand in keys.HANDS:
            hands[hand] = {
                "num_channels": layout(hand).num_channels,
                "raw_index": layout(hand).raw_index.tolist(),
                "count": int(self.count.get(hand, 0)),
                "mean": self.mean[hand].tolist(),
                "std": self.std[hand].tolist(),
            }
        return {
            "format": STATS_FORMAT,
            "version": STATS_VERSION,
            "std_floor": self.std_floor,
            "clip": self.clip,
            "hands": hands,
        }

    @classmethod
    def _from_doc(cls, doc: dict, path: Path) -> "ChannelStats":
        """``doc``: an object whose ``format`` :meth:`load` has checked."""
        mean, std, count = {}, {}, {}
        hands = doc.get("hands")
        if not isinstance(hands, dict):
            raise ValueError(f"{path}: field 'hands' missing")
        for hand in keys.HANDS:
            entry = hands.get(hand)
            if not isinstance(entry, dict):
                raise ValueError(f"{path}: field 'hands.{hand}' missing")
            if entry.get("raw_index") != layout(hand).raw_index.tolist():
                raise ValueError(
                    f"{path}: field 'hands.{hand}.raw_index' does not match the {hand} glove map"
                )
            for name, table in (("mean", mean), ("std", std)):
                try:
                    table[hand] = np.asarray(entry[name], dtype=np.float64)
                except (KeyError, TypeError, ValueError):
                    raise ValueError(f"{path}: field 'hands.{hand}.{name}' missing or not numeric")
            count[hand] = int(entry.get("count", 0))
        try:
            return cls(mean=mean, std=std, count=count,
                       std_floor=float(doc.get("std_floor", keys.STD_FLOOR)),
                       clip=float(doc.get("clip", keys.STANDARDIZED_CLIP)))
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from exc


class ChannelStatsAccumulator:
    """Streaming per-channel mean/variance (Chan et al.'s batched Welford, float64)."""

    def __init__(self):
        self._n = {h: 0 for h in keys.HANDS}
        self._mean = {h: np.zeros(layout(h).num_channels) for h in keys.HANDS}
        self._m2 = {h: np.zeros(layout(h).num_channels) for h in keys.HANDS}

    def update(self, pressure: np.ndarray) -> None:
        """Add frames: ``pressure`` (..., 2, 21, 21), NaN or 0 off-hand; NaN on-hand counts as 0."""
        for hand, values in pressure_to_channels(pressure).items():
            x = values.reshape(-1, values.shape[-1]).astype(np.float64)  # (frames, N)
            nb = x.shape[0]
            if nb == 0:
                continue
            mb = x.mean(axis=0)
            m2b = ((x - mb) ** 2).sum(axis=0)
            na = self._n[hand]
            n = na + nb
            delta = mb - self._mean[hand]
            self._mean[hand] = self._mean[hand] + delta * (nb / n)
            self._m2[hand] = self._m2[hand] + m2b + delta**2 * (na * nb / n)
            self._n[hand] = n

    @property
    def count(self) -> dict[str, int]:
        return dict(self._n)

    def finalize(self, std_floor: float = keys.STD_FLOOR,
                 clip: float = keys.STANDARDIZED_CLIP) -> ChannelStats:
        if min(self._n.values()) == 0:
            raise ValueError("no frames were added to the channel statistics")
        std = {h: np.sqrt(self._m2[h] / self._n[h]) for h in keys.HANDS}
        return ChannelStats(mean={h: m.copy() for h, m in self._mean.items()}, std=std,
                            count=dict(self._n), std_floor=std_floor, clip=clip)


def compute_channel_stats(pressure_iter: Iterable[np.ndarray], **kwargs) -> ChannelStats:
    """Channel statistics over every frame of an iterable of (..., 2, 21, 21) pressure arrays.

    Pass only training frames. ``kwargs`` go to :meth:`ChannelStatsAccumulator.finalize`.
    """
    acc = ChannelStatsAccumulator()
    for pressure in pressure_iter:
        acc.update(pressure)
    return acc.finalize(**kwargs)


# ------------------------------------------------------------------------------ contact
@dataclass(frozen=True)
class HandContact:
    """Contact and force of one hand (or of both, with a trailing hand axis), per frame."""

    force: np.ndarray
    """(...,) float64 sum of the pressure taxels' normalised values (flexion excluded)."""
    contact_area: np.ndarray
    """(...,) float64 share of pressure taxels pressed (value > 0.05)."""
    in_contact: np.ndarray
    """(...,) bool, contact_area > 0.02."""
    cop: np.ndarray
    """(..., 2) float64 centre of pressure (row, col) in grid cells; NaN without pressure."""


def hand_contact(grid: np.ndarray, hand: str,
                 taxel_threshold: float = keys.CONTACT_TAXEL_THRESHOLD,
                 area_fraction: float = keys.CONTACT_AREA_FRACTION) -> HandContact:
    """Contact of one hand from its (..., 21, 21) grid (NaN read as 0).

    The threshold is compared in the grid's own float type, so a float32 or float16 grid holding
    exactly 0.05 is not pressed. The centre of pressure is the mean (row, col) of the taxels'
    representative cells weighted by their values clipped at 0.
    """
    lay = layout(hand)
    values = grid_to_channels(grid, hand)[..., lay.pressure_index]  # (..., P)
    thr = np.asarray(taxel_threshold, dtype=values.dtype)
    pressed = values > thr
    area = pressed.mean(axis=-1, dtype=np.float64)
    v64 = values.astype(np.float64)
    force = v64.sum(axis=-1)
    w = np.clip(v64, 0.0, None)
    total = w.sum(axis=-1, keepdims=True)  # (..., 1)
    cells = lay.cells[lay.pressure_index].astype(np.float64)  # (P, 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        cop = (w @ cells) / total  # (..., 2)
    cop = np.where(total > 0, cop, np.nan)
    return HandContact(force=force, contact_area=area, in_contact=area > area_fraction, cop=cop)


def pressure_contact(pressure: np.ndarray, **kwargs) -> HandContact:
    """:func:`hand_contact` of both hands of (..., 2, 21, 21) pressure; fields gain a hand axis
    before any trailing one: force (..., 2), cop (..., 2, 2)."""
    pressure = np.asarray(pressure)
    if pressure.shape[-3:] != (2, keys.GRID_SIZE, keys.GRID_SIZE):
        raise ValueError(f"pressure must end in (2, 21, 21), got shape {pressure.shape}")
    per = [hand_contact(pressure[..., i, :, :], h, **kwargs) for i, h in enumerate(keys.HANDS)]
    return HandContact(
        force=np.stack([c.force for c in per], axis=-1),
        contact_area=np.stack([c.contact_area for c in per], axis=-1),
        in_contact=np.stack([c.in_contact for c in per], axis=-1),
        cop=np.stack([c.cop for c in per], axis=-2),
    )

"""What a glove pressure value may be, and what happens to one that is not.

The corpus format (FORMAT.md, ``pressure_grids.npz``) fixes a reading: float32 in [0, 1] on the
on-hand cells (baseline-subtracted, normalised by the episode's maxima), NaN on the off-hand
cells. Every consumer -- the live window (:mod:`dtwm_data.window`), the episode reader
(:mod:`dtwm_data.episode`) and through them the bag writer -- classifies a value the same way,
here. Classes of on-hand values and the decision for each (off-hand cells are always set to NaN
first, so they never count):

=====================================  ===========  ==================================================
on-hand value                          decision     why
=====================================  ===========  ==================================================
in [0, 1]                              keep         the format's range
in [-0.05, 0) or (1, 1.5]              **clip**     baseline drift below the 0.05 contact threshold, or
                                                    a press harder than the normalisation maximum of
                                                    the calibration; the reading is still meaningful
                                                    and saturates where the model's standardisation
                                                    saturates anyway
NaN on some cells                      **repair**   a taxel not read this frame: 0, as the offline
                                                    reader has always done (training saw the same)
NaN on every on-hand cell              **dead**     the glove sends nothing: no reading, never "no
                                                    contact"
+-inf, or outside [-0.05, 1.5]         **reject**   not a normalised reading (overflow, raw counts,
(e.g. 1e30, 7.0, -0.5)                              a unit error): the whole message is unusable
=====================================  ===========  ==================================================

A rejected or dead reading is treated as *no reading* (on-hand zeros, flagged), so everything
handed on is finite on-hand; :class:`PressureQuality` says why, ordered by severity.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

VALID_RANGE = (0.0, 1.0)
"""The format's on-hand range (FORMAT.md)."""
CLIP_BAND = (-0.05, 1.5)
"""On-hand values in this band but outside ``VALID_RANGE`` are clipped into it; values outside
it reject the message."""


class PressureQuality(IntEnum):
    """One reading's (or one window slot's) data quality, worst last."""

    OK = 0
    CLIPPED = 1
    """Values slightly outside [0, 1] were clipped."""
    REPAIRED = 2
    """Some on-hand cells were NaN and were set to 0."""
    MISSING = 3
    """No message within the sync tolerance (window slots only)."""
    REJECTED = 4
    """+-inf or a value outside the clip band: the message was not used."""
    DEAD = 5
    """Every on-hand cell NaN: the glove sends nothing."""

    @property
    def label(self) -> str:
        return QUALITY_LABELS[self]

    @property
    def usable(self) -> bool:
        """The reading's values are used (possibly clipped or repaired)."""
        return self <= PressureQuality.REPAIRED


QUALITY_LABELS = {
    PressureQuality.OK: "ok",
    PressureQuality.CLIPPED: "clipped",
    PressureQuality.REPAIRED: "NaN cells set to 0",
    PressureQuality.MISSING: "missing",
    PressureQuality.REJECTED: "rejected (non-finite or out of range)",
    PressureQuality.DEAD: "dead glove (all on-hand cells NaN)",
}


@dataclass
class GridCheck:
    """The verdict on one or more readings of one hand."""

    grid: np.ndarray | None
    """Cleaned values (finite on-hand, NaN off-hand), or None when not usable."""
    quality: PressureQuality
    """The worst class found (a single frame) -- see the module docstring."""
    nan_cells: int = 0
    """On-hand cells that were NaN (set to 0)."""
    inf_cells: int = 0
    """On-hand cells that were +-inf."""
    out_of_band: int = 0
    """On-hand finite cells outside ``CLIP_BAND``."""
    clipped: int = 0
    """On-hand cells clipped into ``VALID_RANGE``."""

    @property
    def usable(self) -> bool:
        return self.quality.usable


def classify(values: np.ndarray, onhand: np.ndarray) -> dict[str, np.ndarray]:
    """Per-class masks of (..., 21, 21) ``values`` over the on-hand cells (off-hand ignored):
    ``nan``, ``inf``, ``out_of_band``, ``clip`` (in the band, outside the range), ``dead``
    (..., every on-hand cell NaN)."""
    v = np.asarray(values, dtype=np.float32)
    with np.errstate(invalid="ignore"):
        nan = np.isnan(v) & onhand
        inf = np.isinf(v) & onhand
        finite = np.isfinite(v) & onhand
        lo, hi = CLIP_BAND
        out = finite & ((v < lo) | (v > hi))
        clip = finite & ~out & ((v < VALID_RANGE[0]) | (v > VALID_RANGE[1]))
    dead = nan.sum(axis=(-2, -1)) == int(onhand.sum())
    return {"nan": nan, "inf": inf, "out_of_band": out, "clip": clip, "dead": dead}


def check_grid(grid: np.ndarray, onhand: np.ndarray) -> GridCheck:
    """One (21, 21) reading -> its verdict and, when usable, the cleaned grid."""
    grid = np.asarray(grid, dtype=np.float32)
    m = classify(grid, onhand)
    counts = dict(nan_cells=int(m["nan"].sum()), inf_cells=int(m["inf"].sum()),
                  out_of_band=int(m["out_of_band"].sum()), clipped=int(m["clip"].sum()))
    if bool(m["dead"]):
        return GridCheck(None, PressureQuality.DEAD, **counts)
    if counts["inf_cells"] or counts["out_of_band"]:
        return GridCheck(None, PressureQuality.REJECTED, **counts)
    quality = (PressureQuality.REPAIRED if counts["nan_cells"] else
               PressureQuality.CLIPPED if counts["clipped"] else PressureQuality.OK)
    return GridCheck(clean(grid, onhand), quality, **counts)


def clean(values: np.ndarray, onhand: np.ndarray, bad_to: float = 0.0) -> np.ndarray:
    """(..., 21, 21) values -> float32, NaN off-hand, on-hand NaN / inf / out-of-band cells set
    to ``bad_to`` and in-band values clipped to ``VALID_RANGE``. Never returns a non-finite
    on-hand value."""
    v = np.asarray(values, dtype=np.float32)
    lo, hi = CLIP_BAND
    with np.errstate(invalid="ignore"):
        bad = ~np.isfinite(v) | (v < lo) | (v > hi)
    v = np.clip(np.where(bad, np.float32(bad_to), v), *VALID_RANGE)
    return np.where(onhand, v, np.float32(np.nan)).astype(np.float32)

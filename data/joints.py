"""WiLoR hand joints: per-frame validity and gap filling (paper, appendix "Dataset and
preprocessing").

A joint record is invalid when it is null, irregular (not 21 x 3 numbers), non-finite, entirely
zero, or has any coordinate with |v| > 1000. Gaps of at most 30 invalid frames between two valid
frames are filled by linear interpolation in 3D; longer gaps, and gaps at either end of the
sequence, stay invalid (NaN) so the hand is left undrawn.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from . import keys

JOINT_SHAPE = (keys.NUM_JOINTS, 3)


def joints_valid(joints: np.ndarray, abs_max: float = keys.JOINT_ABS_MAX) -> np.ndarray:
    """(..., 21, 3) joints -> (...,) bool validity: all finite, not all zero, all |v| <= abs_max."""
    joints = np.asarray(joints, dtype=np.float64)
    if joints.shape[-2:] != JOINT_SHAPE:
        raise ValueError(f"joints must end in (21, 3), got shape {joints.shape}")
    finite = np.isfinite(joints).all(axis=(-2, -1))
    with np.errstate(invalid="ignore"):
        bounded = (np.abs(joints) <= abs_max).all(axis=(-2, -1))
        nonzero = (joints != 0).any(axis=(-2, -1))
    return finite & bounded & nonzero


def joint_record(entry: Any, abs_max: float = keys.JOINT_ABS_MAX) -> np.ndarray | None:
    """One hand's joint record from a JSON row -> (21, 3) float32, or None when invalid."""
    if entry is None or isinstance(entry, (str, bytes, dict)):
        return None
    try:
        arr = np.asarray(entry)
    except (ValueError, TypeError):  # ragged nesting
        return None
    if arr.shape != JOINT_SHAPE or arr.dtype.kind not in "iuf":
        return None
    if not joints_valid(arr, abs_max):
        return None
    return arr.astype(np.float32)


def hand_records_to_array(entries: Sequence[Any],
                          abs_max: float = keys.JOINT_ABS_MAX) -> tuple[np.ndarray, np.ndarray]:
    """A sequence of one hand's per-frame records -> (joints (T, 21, 3) float32 NaN = invalid,
    valid (T,) bool)."""
    t = len(entries)
    joints = np.full((t,) + JOINT_SHAPE, np.nan, dtype=np.float32)
    valid = np.zeros(t, dtype=bool)
    for i, entry in enumerate(entries):
        arr = joint_record(entry, abs_max)
        if arr is not None:
            joints[i] = arr
            valid[i] = True
    return joints, valid


def joint_rows_to_array(rows: Sequence[Any],
                        abs_max: float = keys.JOINT_ABS_MAX) -> tuple[np.ndarray, np.ndarray]:
    """WiLoR rows (dicts with ``left_pos`` / ``right_pos``) -> (joints (T, 2, 21, 3) float32,
    NaN where invalid; valid (T, 2) bool). A row that is not a dict, or lacks a key, is invalid
    for that hand."""
    per_hand = []
    for hand in keys.HANDS:
        key = keys.KEY_JOINTS[hand]
        entries = [row.get(key) if isinstance(row, dict) else None for row in rows]
        per_hand.append(hand_records_to_array(entries, abs_max))
    joints = np.stack([j for j, _ in per_hand], axis=1)  # (T, 2, 21, 3)
    valid = np.stack([v for _, v in per_hand], axis=1)  # (T, 2)
    return joints, valid


def _fill_one(joints: np.ndarray, valid: np.ndarray, max_gap: int) -> tuple[np.ndarray, np.ndarray]:
    """Gap filling of one hand: joints (T, 21, 3), valid (T,)."""
    t = valid.shape[0]
    out = np.where(valid[:, None, None], joints, np.nan).astype(np.float32)
    good = np.flatnonzero(valid)
    if good.size < 2 or max_gap <= 0:
        return out, valid.copy()
    frames = np.arange(t)
    nxt_pos = np.searchsorted(good, frames, side="left")  # first valid >= t
    has_next = nxt_pos < good.size
    has_prev = nxt_pos > 0
    prev = good[np.clip(nxt_pos - 1, 0, good.size - 1)]
    nxt = good[np.clip(nxt_pos, 0, good.size - 1)]
    gap = nxt - prev - 1
    fill = ~valid & has_prev & has_next & (gap <= max_gap)
    if not fill.any():
        return out, valid.copy()
    idx = np.flatnonzero(fill)
    a, b = prev[idx], nxt[idx]
    w = ((idx - a) / (b - a)).astype(np.float64)[:, None, None]  # (F, 1, 1)
    j64 = joints.astype(np.float64)
    out[idx] = ((1.0 - w) * j64[a] + w * j64[b]).astype(np.float32)
    return out, valid | fill


def fill_gaps(joints: np.ndarray, valid: np.ndarray,
              max_gap: int = keys.MAX_INTERP_GAP) -> tuple[np.ndarray, np.ndarray]:
    """Fill gaps of at most ``max_gap`` invalid frames by linear interpolation in 3D.

    ``joints`` (T, ..., 21, 3) and ``valid`` (T, ...) with matching middle dims (e.g. (T, 2) for
    both hands). Interpolation needs a valid frame on both sides, so frames before the first or
    after the last valid one are never filled (a stream window is never filled from its future).
    Frames marked valid whose joints are not finite are treated as invalid. Returns
    (joints float32 with NaN where still invalid, valid bool).
    """
    joints = np.asarray(joints)
    valid = np.asarray(valid, dtype=bool)
    if joints.shape[-2:] != JOINT_SHAPE or joints.shape[:-2] != valid.shape or valid.ndim < 1:
        raise ValueError(
            "joints (T, ..., 21, 3) and valid (T, ...) must agree, "
            f"got {joints.shape}, {valid.shape}"
        )
    valid = valid & np.isfinite(joints).all(axis=(-2, -1))
    t = valid.shape[0]
    flat_j = joints.reshape((t, -1) + JOINT_SHAPE)  # (T, M, 21, 3), M = product of middle dims
    flat_v = valid.reshape(t, -1)  # (T, M)
    out_j = np.empty(flat_j.shape, dtype=np.float32)
    out_v = np.empty(flat_v.shape, dtype=bool)
    for m in range(flat_v.shape[1]):
        out_j[:, m], out_v[:, m] = _fill_one(flat_j[:, m], flat_v[:, m], max_gap)
    return out_j.reshape(joints.shape), out_v.reshape(valid.shape)

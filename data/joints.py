"""WiLoR hand joints: per-frame validity and gap filling (paper, appendix "Dataset and
preprocessing").

A joint record is invalid when it is null, irregular (not 21 x 3 numbers), non-finite, entirely
zero, or has any coordinate with |v| > 1000. Gaps of at most 30 invalid frames between two valid
frames are filled by linear interpolation in 3D; longer gaps, and gaps at either end of the
sequence, stay invalid (NaN) so the hand is left undrawn.

Causal filling: the node fills a window ending at frame K only from frames at or
before K (:func:`fill_observed`); offline code that stands for such a window uses the same rule
(:func:`fill_until` for one window, :func:`last_detection` to derive it for every K from one
whole-stream fill).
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


def fill_observed(joints: np.ndarray, detected: np.ndarray, max_gap: int = keys.MAX_INTERP_GAP,
                  anchor: tuple[int, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The node's joint filling of an observed window: one hand's (T, 21, 3) joints and (T,)
    detections, whose last row is frame K. Gaps inside the window are filled by
    :func:`fill_gaps`; ``anchor`` = (lag, (21, 3) joints) is the last detection before the
    window, ``lag`` >= 1 frames before its first row, which lets a gap at the window's start be
    filled. Nothing after frame K is read, so a gap that reaches K stays invalid (the hand is
    left undrawn until it is detected again). This is the one rule of the node
    (``ObservedWindow``), the clip cache and the hand head's features."""
    if anchor is None or max_gap <= 0:
        return fill_gaps(joints, detected, max_gap)
    lag, first = anchor
    lag = max(1, int(lag))
    ext_j = np.full((lag + len(detected),) + joints.shape[1:], np.nan, dtype=np.float32)
    ext_v = np.zeros(lag + len(detected), dtype=bool)
    ext_j[0], ext_v[0] = first, True
    ext_j[lag:], ext_v[lag:] = joints, detected
    filled, ok = fill_gaps(ext_j, ext_v, max_gap)  # (lag + T, 21, 3), (lag + T,)
    return filled[lag:], ok[lag:]


def fill_until(joints: np.ndarray, valid: np.ndarray, start: int, end: int,
               max_gap: int = keys.MAX_INTERP_GAP) -> tuple[np.ndarray, np.ndarray]:
    """Frames ``start..end`` (inclusive) of a recorded stream (T, ..., 21, 3) / (T, ...) filled
    the way the node fills a window ending at K = ``end``: :func:`fill_observed` on those
    frames, anchored on the last detection before ``start`` (at most ``max_gap + 1`` frames
    back, as the node looks). Only frames at or before ``end`` are read."""
    joints = np.asarray(joints)
    valid = np.asarray(valid, dtype=bool) & np.isfinite(joints).all(axis=(-2, -1))
    if not 0 <= start <= end < valid.shape[0]:
        raise ValueError(f"need 0 <= start <= end < {valid.shape[0]}, got {start}, {end}")
    lo = max(0, start - max_gap - 1)
    j, v = joints[start:end + 1], valid[start:end + 1]
    m_all = int(np.prod(valid.shape[1:], dtype=np.int64))  # hands (or other middle dims)
    flat_j = j.reshape((len(v), m_all) + JOINT_SHAPE)
    flat_v = v.reshape(len(v), m_all)
    past_j = joints[lo:start].reshape((start - lo, m_all) + JOINT_SHAPE)
    past_v = valid[lo:start].reshape(start - lo, m_all)
    out_j = np.empty(flat_j.shape, dtype=np.float32)
    out_v = np.empty(flat_v.shape, dtype=bool)
    for m in range(flat_v.shape[1]):
        seen = np.flatnonzero(past_v[:, m])
        anchor = (start - lo - seen[-1], past_j[seen[-1], m]) if seen.size else None
        out_j[:, m], out_v[:, m] = fill_observed(flat_j[:, m], flat_v[:, m], max_gap, anchor)
    return out_j.reshape(j.shape), out_v.reshape(v.shape)


def last_detection(detected: np.ndarray) -> np.ndarray:
    """(T, ...) int: the latest frame at or before each frame with a detection, -1 when none.

    With it a whole-stream :func:`fill_gaps` gives the node's filling of any window: in a
    window ending at K, frame j <= K is valid exactly when the whole-stream fill made it valid
    and ``j <= last_detection(detected)[K]`` (an interior gap closed by a detection at or before
    K interpolates the same two detections; a gap still open at K is never filled). The tests
    check this against :func:`fill_until`."""
    det = np.asarray(detected, bool)
    frames = np.arange(det.shape[0]).reshape((-1,) + (1,) * (det.ndim - 1))
    return np.maximum.accumulate(np.where(det, frames, -1), axis=0)

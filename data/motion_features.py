"""What the hand motion head reads, and its training windows (numpy).

Per hand and frame K, from streams every window has (the node's ``ObservedWindow``, a clip, an
episode): the hand's image track (centroid of its rendered skeleton, as the node places a hand)
over the last ``history`` frames relative to frame K, the pose at K (joints relative to the
wrist, wrist depth), the position at K, which hand; with ``touch`` also the glove: mean on-hand
pressure and contact area per frame, their 4-frame trend and the peak. The target is the track's
displacement from frame K at each of the next ``horizon`` frames.

Causal filling: the training windows see the joints as the node does. An episode is
gap-filled once (``joints.fill_gaps``), and the window ending at K treats a frame j <= K as
valid only when it lies at or before the last detection at or before K
(``joints.last_detection``), which is exactly ``joints.fill_until``'s (the node's) filling of
that window; a window whose frame K is not detected is skipped, as the node has no hand there.
The targets (frames after K) keep the whole-episode fill: ground truth, never an input.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import keys
from .channels import onhand_mask
from .joints import fill_gaps, last_detection
from .skeleton import skeleton_centroids

TRACK_HW = (96, 128)
"""Render size of the skeletons whose centroids are the hand tracks (the model's resolution)."""
CONTACT_LEVEL = 0.05
"""Normalised pressure above which a cell counts as in contact."""


def hand_tracks(joints: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T, 2, 21, 3) joints, (T, 2) valid -> centroids (T, 2, 2) normalised (y, x), valid (T, 2):
    the rendered skeletons' centroids, as the node places a hand (WiLoR intrinsics of the
    EgoTouch chest camera, the model's input builder's choice)."""
    return skeleton_centroids(joints, valid, (keys.CAMERA_H, keys.CAMERA_W), TRACK_HW)


def feature_size(history: int, touch: bool) -> int:
    base = history * 3 + keys.NUM_JOINTS * 3 + 1 + 2 + 1
    return base + (2 * history + 3 if touch else 0)


def hand_features(cen: np.ndarray, ok: np.ndarray, joints: np.ndarray, pressure: np.ndarray,
                  k: int, hand: int, history: int, touch: bool,
                  last: int | None = None) -> np.ndarray:
    """One hand's features at frame K (needs frames K-history+1 .. K); (feature_size,) float32.
    ``last``: the last detection at or before K when ``ok`` is a whole-episode fill; frames after
    it count as invalid (the node's causal filling, see the module docstring)."""
    if k < history - 1:
        raise ValueError(f"hand features need {history} frames up to K, got K = {k}")
    sl = slice(k - history + 1, k + 1)
    v = ok[sl, hand]
    if last is not None:
        v = v & (np.arange(sl.start, sl.stop) <= last)
    rel = np.where(v[:, None], cen[sl, hand] - cen[k, hand], 0.0) * 10.0
    pose = np.nan_to_num(joints[k, hand] - joints[k, hand, :1]).reshape(-1) * 10.0
    depth = np.nan_to_num(joints[k, hand, 0, 2:3])
    parts = [rel.reshape(-1), v.astype(np.float32), pose, depth, cen[k, hand], [float(hand)]]
    if touch:
        on = onhand_mask()[hand]
        p = np.nan_to_num(np.asarray(pressure[sl, hand], np.float32))[:, on]
        force, area = p.mean(1), (p > CONTACT_LEVEL).mean(1)
        parts += [force * 5.0, area * 5.0, [force[-1] - force[-5], area[-1] - area[-5], force.max() * 5.0]]
    return np.concatenate([np.asarray(x, np.float32).reshape(-1) for x in parts])


@dataclass
class HandStream:
    """One episode's (or clip's) streams, as the features read them."""

    centroids: np.ndarray
    """(T, 2, 2) normalised (y, x) hand track."""
    valid: np.ndarray
    """(T, 2) bool."""
    joints: np.ndarray
    """(T, 2, 21, 3) camera-frame metres (gap-filled)."""
    pressure: np.ndarray
    """(T, 2, 21, 21) normalised pressure (NaN or 0 off-hand)."""
    last: np.ndarray | None = None
    """(T, 2) int: the last detection at or before each frame (-1 none; causal filling); None:
    ``valid`` are the detections."""

    def __post_init__(self):
        if self.last is None:
            self.last = last_detection(np.asarray(self.valid, bool))


def stream_from_arrays(joints: np.ndarray, valid: np.ndarray, pressure: np.ndarray,
                       detected: np.ndarray | None = None) -> HandStream:
    """A stream from gap-filled ``joints`` / ``valid`` and the raw ``detected`` flags (None:
    ``valid`` are the detections, e.g. arrays that were filled causally already)."""
    cen, ok = hand_tracks(joints, valid)
    det = np.asarray(valid if detected is None else detected, bool) & np.asarray(valid, bool)
    return HandStream(cen, ok, np.asarray(joints, np.float32),
                      np.nan_to_num(np.asarray(pressure, np.float32)).astype(np.float16),
                      last_detection(det))


def corpus_streams(corpus: str | Path) -> list[HandStream]:
    """Every episode of a corpus (EgoTouch layout; the chest video is not needed)."""
    from .episode import find_episodes, read_episode

    out = []
    for path in find_episodes(corpus):
        ep = read_episode(path, check_video=False, load_raw=False, require_video=False)
        joints, valid = fill_gaps(ep.joints, ep.joints_valid, keys.MAX_INTERP_GAP)
        out.append(stream_from_arrays(joints, valid, ep.pressure, detected=ep.joints_valid))
    return out


def hand_windows(streams: list[HandStream], history: int, horizon: int, touch: bool,
                 stride: int = 3, with_index: bool = False) -> tuple[np.ndarray, ...]:
    """Every ``stride``-th frame K of every stream, per hand valid at K -> features (N, F),
    targets (N, horizon, 2) normalised displacement from K (0 where unknown), mask (N, horizon);
    ``with_index`` also gives each window's (stream, K, hand) (N, 3) int, for features read
    from elsewhere at the same windows."""
    xs, ys, ms, index = [], [], [], []
    for i, s in enumerate(streams):
        t_len = s.centroids.shape[0]
        for k in range(history - 1, t_len - 1, stride):
            fut = np.arange(k + 1, k + 1 + horizon)
            inside = fut < t_len
            fut = np.minimum(fut, t_len - 1)
            for h in range(2):
                if not s.valid[k, h] or s.last[k, h] != k:  # frame K itself undetected: no hand
                    continue
                m = inside & s.valid[fut, h]
                ys.append(np.where(m[:, None], s.centroids[fut, h] - s.centroids[k, h], 0.0))
                ms.append(m)
                xs.append(hand_features(s.centroids, s.valid, s.joints, s.pressure, k, h, history,
                                        touch, last=int(s.last[k, h])))
                index.append((i, k, h))
    if not xs:
        raise ValueError("no hand window: every stream is shorter than the history or has no valid hand")
    out = (np.stack(xs).astype(np.float32), np.stack(ys).astype(np.float32), np.stack(ms))
    return out + (np.asarray(index, np.int64),) if with_index else out

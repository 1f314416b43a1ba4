"""Tiny hand-written EgoTouch episodes in the real file layout, for the reader tests.

Small on purpose (a few frames, a small video) so a test writes one in milliseconds; every
file can be replaced or broken by the caller to build the malformed cases.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from dtwm_data import keys, maps

VIDEO_HW = (48, 64)
RED, BLUE = 200, 40  # constant R and B of every frame; G encodes the frame index


def frame_green(i: int) -> int:
    """Green level of frame ``i`` (distinct per frame, far enough apart to survive mp4v)."""
    return 10 + 24 * (i % 10)


def write_video(path: Path, num_frames: int, hw=VIDEO_HW, fps: float = keys.FPS) -> None:
    """Solid-colour RGB frames (R, G=frame_green(i), B) written as mp4v."""
    h, w = hw
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    assert writer.isOpened(), "OpenCV cannot write mp4v here"
    for i in range(num_frames):
        rgb = np.empty((h, w, 3), dtype=np.uint8)
        rgb[...] = (RED, frame_green(i), BLUE)
        writer.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    writer.release()


def raw_to_grid(raw: np.ndarray, hand: str, scale: float = 135.0) -> np.ndarray:
    """(T, 256) raw bytes -> (T, 21, 21) grid in [0, 1] through the real map, NaN off-hand."""
    cm = maps.cell_channel_grid(hand)
    grid = np.full(raw.shape[:1] + cm.shape, np.nan, dtype=np.float32)
    on = cm >= 0
    grid[:, on] = raw[:, cm[on]] / scale
    return grid


def example_joints(num_frames: int, rng: np.random.Generator) -> np.ndarray:
    """(T, 2, 21, 3) plausible camera-frame joints (metres, z ~ 0.5 m)."""
    base = np.stack([np.full(3, [-0.01, 0.0, 0.5]), np.full(3, [0.01, 0.0, 0.5])])  # (2, 3)
    j = base[None, :, None, :] + rng.normal(0, 0.002, (num_frames, 2, keys.NUM_JOINTS, 3))
    return j


def write_episode(root: Path, scene: str = "Home", task: str = "open_a_spray_can",
                  name: str = "20240501_101500_250", num_frames: int = 9, *,
                  video_frames: int | None = None, seed: int = 0, wilor: bool = True,
                  wilor_as_list: bool = False, drop_quat_rows: tuple[int, ...] = (),
                  missing_hands: dict[int, str] | None = None) -> Path:
    """Write one episode folder and return it.

    ``missing_hands`` maps frame -> 'null' | 'nan' | 'zero' for the right hand's record.
    """
    rng = np.random.default_rng(seed)
    ep = Path(root) / scene / task / name
    ep.mkdir(parents=True, exist_ok=True)
    raw = rng.integers(0, 136, size=(num_frames, 2, keys.RAW_CHANNELS))
    grids = {h: raw_to_grid(raw[:, i], h) for i, h in enumerate(keys.HANDS)}
    np.savez(ep / keys.PRESSURE_GRIDS,
             **{keys.KEY_GRID[h]: g for h, g in grids.items()},
             **{keys.KEY_BASELINE[h]: np.array(True) for h in keys.HANDS},
             **{keys.KEY_GRID_SIZE: np.array(21), keys.KEY_NUM_FRAMES: np.array(num_frames),
                keys.KEY_TACTILE_MAX: np.array(51.0), keys.KEY_BEND_MAX: np.array(90.0),
                keys.KEY_SEPARATE_NORMALIZATION: np.array(True)})
    t0 = 1714558500.25
    with open(ep / keys.JQ_PRESSURE, "w") as f:
        for i in range(num_frames):
            row = {keys.KEY_TS: t0 + i / keys.FPS, keys.KEY_FRAME_INDEX: i,
                   keys.KEY_SENSOR["left"]: raw[i, 0].tolist(),
                   keys.KEY_SENSOR["right"]: raw[i, 1].tolist()}
            if i not in drop_quat_rows:
                row[keys.KEY_QUAT["left"]] = [1.0, 0.0, 0.0, 0.0]
                row[keys.KEY_QUAT["right"]] = [0.0, 1.0, 0.0, 0.0]
            f.write(json.dumps(row) + "\n")
    if wilor:
        joints = example_joints(num_frames, rng)
        rows = []
        for i in range(num_frames):
            right = joints[i, 1].tolist()
            kind = (missing_hands or {}).get(i)
            if kind == "null":
                right = None
            elif kind == "nan":
                right = np.full((21, 3), np.nan).tolist()
            elif kind == "zero":
                right = np.zeros((21, 3)).tolist()
            rows.append({keys.KEY_JOINTS["left"]: joints[i, 0].tolist(),
                         keys.KEY_JOINTS["right"]: right})
        with open(ep / keys.WILOR_HANDS, "w") as f:
            if wilor_as_list:
                json.dump(rows, f)
            else:
                f.writelines(json.dumps(r) + "\n" for r in rows)
    write_video(ep / keys.CHEST_VIDEO, num_frames if video_frames is None else video_frames)
    return ep


def rewrite_npz(ep: Path, **changes) -> None:
    """Replace (or, with value None, drop) keys of an episode's pressure_grids.npz."""
    path = ep / keys.PRESSURE_GRIDS
    with np.load(path) as npz:
        data = {k: npz[k] for k in npz.files}
    for k, v in changes.items():
        if v is None:
            data.pop(k, None)
        else:
            data[k] = v
    np.savez(path, **data)


__all__ = ["write_episode", "write_video", "rewrite_npz", "raw_to_grid", "frame_green",
           "example_joints"]

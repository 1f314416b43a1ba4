"""The contact sheet of one prediction: rows observed | predicted | ground truth, each frame
with both hands' pressure grids beside it (``dtwm predict``, the demo, the benchmarks)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from . import keys


def pressure_panel(pressure: np.ndarray | None, onhand: np.ndarray, height: int) -> np.ndarray:
    """(2, 21, 21) normalised grids -> (height, height // 2 ... ) RGB panel: left hand above
    right, inferno colours, off-hand cells dark grey; None -> an empty (dark) panel."""
    side = height // 2
    panel = np.full((2 * side, side, 3), 24, np.uint8)
    if pressure is None:
        return panel
    for h in range(2):
        grid = np.clip(np.nan_to_num(pressure[h].astype(np.float32)), 0, 1)
        img = cv2.applyColorMap((grid * 255).astype(np.uint8), cv2.COLORMAP_INFERNO)[..., ::-1]
        img[~onhand[h]] = 60
        panel[h * side:(h + 1) * side] = cv2.resize(img, (side, side), interpolation=cv2.INTER_NEAREST)
    return panel


def _label(img: np.ndarray, text: str, org=(3, 12), scale: float = 0.35) -> None:
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 2, cv2.LINE_AA)
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 1, cv2.LINE_AA)


def _tile(frame: np.ndarray, pressure, onhand, index: int) -> np.ndarray:
    frame = frame.copy()
    _label(frame, f"{index}")
    panel = pressure_panel(pressure, onhand, frame.shape[0])
    panel = np.pad(panel, ((0, frame.shape[0] - panel.shape[0]), (0, 0), (0, 0)))
    return np.concatenate([frame, panel, np.zeros((frame.shape[0], 4, 3), np.uint8)], axis=1)


def contact_sheet(observed: np.ndarray, predicted: np.ndarray, truth: np.ndarray, pressure: np.ndarray,
                  onhand: np.ndarray, observed_k: int, columns: int = 6) -> np.ndarray:
    """Rows observed | predicted | ground truth (uint8 RGB).

    ``observed`` (K+1, H, W, 3), ``predicted`` / ``truth`` (49-K-1, H, W, 3) at one resolution,
    ``pressure`` (49, 2, 21, 21). Observed and ground-truth frames carry their own pressure grids;
    the predicted row's panels stay dark (the model predicts video, not touch).
    """
    onhand = np.asarray(onhand, dtype=bool)
    if onhand.shape != (2, keys.GRID_SIZE, keys.GRID_SIZE):
        raise ValueError(f"contact_sheet: onhand must be (2, 21, 21) (channels.onhand_mask()), got {onhand.shape}")
    obs_idx = np.unique(np.linspace(0, observed_k, columns).round().astype(int))
    fut_idx = np.unique(np.linspace(observed_k + 1, keys.CLIP_FRAMES - 1, columns).round().astype(int))
    rows = []
    for name, frames, idx, first, with_p in (("observed", observed, obs_idx, 0, True),
                                             ("predicted", predicted, fut_idx, observed_k + 1, False),
                                             ("ground truth", truth, fut_idx, observed_k + 1, True)):
        tiles = [_tile(frames[i - first], pressure[i] if with_p else None, onhand, i) for i in idx]
        row = np.concatenate(tiles, axis=1)
        bar = np.zeros((16, row.shape[1], 3), np.uint8)
        _label(bar, name, org=(3, 12), scale=0.4)
        rows.append(np.concatenate([bar, row], axis=0))
    width = max(r.shape[1] for r in rows)
    rows = [np.pad(r, ((0, 0), (0, width - r.shape[1]), (0, 0))) for r in rows]
    return np.concatenate(rows, axis=0)


def write_png(path: str | Path, image_rgb: np.ndarray) -> None:
    """An (H, W, 3) uint8 RGB image as PNG; OSError naming the file when it cannot be written."""
    if not cv2.imwrite(str(path), np.ascontiguousarray(image_rgb[..., ::-1])):
        raise OSError(f"{path}: cannot write the image")

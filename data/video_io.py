"""mp4 reading and writing (OpenCV), frames RGB everywhere outside this module.

One home for what the synthetic corpus, the clip cache, ``dtwm predict``, the demo and the
evaluation readers do with video files: OpenCV's wheels write MPEG-4 Part 2 (FourCC ``mp4v``)
and decode what FFmpeg decodes; OpenCV's BGR order never leaves this module. Every error names
the file. The episode reader (``episode.py``) keeps its own capture handling: it counts and
seeks frames of a corpus video and reports problems as ``EpisodeError``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

import cv2
import numpy as np

from . import keys

DEFAULT_FOURCC = "mp4v"


def open_writer(path: str | Path, hw: tuple[int, int], fps: float = keys.FPS,
                fourcc: str = DEFAULT_FOURCC) -> cv2.VideoWriter:
    """An OpenCV writer for (H, W) = ``hw`` frames; it takes BGR (use ``write_frame``)."""
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), float(fps),
                             (int(hw[1]), int(hw[0])))
    if not writer.isOpened():
        raise OSError(f"{path}: OpenCV cannot open a {fourcc!r} video writer here (try 'mp4v')")
    return writer


def write_frame(writer: cv2.VideoWriter, frame_rgb: np.ndarray) -> None:
    """Append one (H, W, 3) uint8 RGB frame."""
    writer.write(np.ascontiguousarray(frame_rgb[..., ::-1]))


def write_video(path: str | Path, frames: Iterable[np.ndarray] | np.ndarray,
                fps: float = keys.FPS, fourcc: str = DEFAULT_FOURCC,
                hw: tuple[int, int] | None = None) -> None:
    """(T, H, W, 3) uint8 RGB frames -> a video file; ``hw`` when ``frames`` is an iterator
    (otherwise the first frame's size). Raises OSError when nothing was written."""
    path = Path(path)
    frames = iter(frames)
    first = next(frames, None)
    if first is None:
        raise ValueError(f"{path}: no frames to write")
    writer = open_writer(path, hw or first.shape[:2], fps, fourcc)
    try:
        write_frame(writer, first)
        for f in frames:
            write_frame(writer, f)
    finally:
        writer.release()
    if not path.is_file() or path.stat().st_size == 0:
        raise OSError(f"{path}: video writer produced no file")


def read_video(path: str | Path) -> np.ndarray:
    """All frames of a video file as (N, H, W, 3) uint8 RGB. Raises FileNotFoundError for a
    missing file, ValueError for one that cannot be opened or holds no decodable frame."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: file is missing")
    cap = cv2.VideoCapture(str(path))
    frames = []
    try:
        if not cap.isOpened():
            raise ValueError(f"{path}: cannot open video")
        while True:
            ok, frame = cap.read()
            if not ok:
                break
            frames.append(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))
    finally:
        cap.release()
    if not frames:
        raise ValueError(f"{path}: no decodable frame")
    return np.stack(frames)


_INTERPOLATIONS = {"auto": None, "model": None, "bilinear": cv2.INTER_LINEAR}


def resize_frames(frames: np.ndarray, hw: tuple[int, int], interpolation: str = "auto") -> np.ndarray:
    """(T, H, W, 3) -> (T, h, w, 3); a no-op (the same array) at the same size.

    ``interpolation``: "auto" averages areas when shrinking and is bilinear when growing (the
    camera frames and contact sheets); "model" averages areas when either side shrinks (how
    the model resizes its observed frames, ``frames_to_tensor``); "bilinear" is bilinear both ways (the evaluation's
    scoring resize, whose figures were measured with it).
    """
    if interpolation not in _INTERPOLATIONS:
        raise ValueError(f"resize_frames: interpolation {interpolation!r} is not one of {sorted(_INTERPOLATIONS)}")
    frames = np.asarray(frames)
    if frames.shape[1:3] == tuple(hw):
        return frames
    interp = _INTERPOLATIONS[interpolation]
    if interp is None:
        shrink = frames.shape[1] > hw[0] or (interpolation == "model" and frames.shape[2] > hw[1])
        interp = cv2.INTER_AREA if shrink else cv2.INTER_LINEAR
    # into one array: a list of resized frames and its stack held the result twice
    out = np.empty((len(frames), hw[0], hw[1]) + frames.shape[3:], dtype=frames.dtype)
    for f, o in zip(frames, out):
        o[...] = cv2.resize(f, (hw[1], hw[0]), interpolation=interp).reshape(o.shape)
    return out

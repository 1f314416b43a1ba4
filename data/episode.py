"""EgoTouch episode reader: one episode folder of the real corpus layout (FORMAT.md).

An episode folder ``<root>/<Scene>/<task>/<YYYYMMDD_HHMMSS_mmm>`` holds ``chest.mp4`` (read
lazily, frames come out RGB), ``pressure_grids.npz`` (the 21x21 rasters DTWM uses),
``jq_pressure.json`` (timestamps, raw glove bytes) and ``wilor_hands.json`` (3D joints). Every
other file (wrist videos, HaMeR and Rokoko joints, masks in either layout, Vive poses, contact
annotations) is ignored, so its absence or variant never matters. Anything wrong with the files
that are read raises :class:`EpisodeError` naming the episode, the file and, where it applies,
the field; corpus-level code catches it, reports the episode and goes on (:func:`iter_episodes`).
"""

from __future__ import annotations

import json
import re
import zipfile
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any, Iterable, Iterator

import cv2
import numpy as np

from . import keys
from .channels import layout
from .errors import SubjectError
from .joints import joint_rows_to_array
from .pressure_quality import CLIP_BAND, VALID_RANGE, classify, clean

_FOLDER_RE = re.compile(r"^(\d{8}_\d{6})_(\d{3})$")
_RAW_NOT_LOADED = "raw not loaded"
MAX_FRAME_GAP_S = 1.0
"""Longest ``ts`` step between consecutive frames that is not a defect: the chest video is a
constant 30 fps, one frame per ``ts`` row, so a longer step cannot be real time between them."""


class EpisodeError(SubjectError):
    """A bad episode: ``str()`` names the episode folder, the file and the field if any."""

    def __init__(self, episode: str | Path, file: str, reason: str, field: str | None = None):
        self.episode = Path(episode)
        self.file = file
        self.field = field
        where = f"{file} field {field!r}" if field else file
        super().__init__(f"episode {self.episode}: {where}", reason)


# ------------------------------------------------------------------------------ paths
def parse_episode_path(path: str | Path) -> tuple[str, str, datetime]:
    """``<root>/<Scene>/<task>/<YYYYMMDD_HHMMSS_mmm>`` -> (scene, task, start time).

    The start time is a naive datetime of the recording clock (the corpus gives no time zone),
    with millisecond precision.
    """
    path = Path(path)
    m = _FOLDER_RE.match(path.name)
    if not m:
        raise EpisodeError(path, path.name, "folder name is not a start time YYYYMMDD_HHMMSS_mmm")
    try:
        start = datetime.strptime(m.group(1), keys.EPISODE_TIME_FORMAT)
    except ValueError as exc:
        raise EpisodeError(path, path.name, f"folder name is not a valid time ({exc})") from None
    start = start.replace(microsecond=int(m.group(2)) * 1000)
    return path.parent.parent.name, path.parent.name, start


def find_episodes(root: str | Path) -> list[Path]:
    """Every episode folder ``root/<Scene>/<task>/<episode>``, sorted; skips ``metadata``, hidden
    folders and plain files. Folders whose name is not a start time are listed too, so that
    reading them reports them instead of dropping them silently."""
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"corpus root {root} is not a directory")

    def subdirs(p: Path) -> list[Path]:
        skip = set(keys.NON_TASK_DIRS)
        return sorted(c for c in p.iterdir()
                      if c.is_dir() and not c.name.startswith(".") and c.name not in skip)

    return [ep for scene in subdirs(root) for task in subdirs(scene) for ep in subdirs(task)]


# ------------------------------------------------------------------------------ files
def read_json_rows(path: Path, episode: Path) -> list[Any]:
    """A JSON Lines file (one value per non-empty line), or a whole-file JSON list."""
    if not path.is_file():
        raise EpisodeError(episode, path.name, "file is missing")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise EpisodeError(episode, path.name, f"cannot be read ({exc})") from None
    if text.lstrip().startswith("["):
        try:
            rows = json.loads(text)
        except ValueError as exc:
            raise EpisodeError(episode, path.name, f"invalid JSON list ({exc})") from None
        return list(rows)
    rows = []
    for lineno, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        try:
            rows.append(json.loads(line))
        except ValueError as exc:
            raise EpisodeError(episode, path.name,
                               f"line {lineno} is not valid JSON ({exc})") from None
    return rows


def _load_npz(episode: Path) -> dict[str, np.ndarray]:
    path = episode / keys.PRESSURE_GRIDS
    if not path.is_file():
        raise EpisodeError(episode, keys.PRESSURE_GRIDS, "file is missing")
    try:
        with np.load(path, allow_pickle=False) as npz:
            return {k: npz[k] for k in npz.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise EpisodeError(episode, keys.PRESSURE_GRIDS, f"cannot be read ({exc})") from None


def _scalar(value: np.ndarray) -> Any:
    return value.item() if value.size == 1 else value.tolist()


def _hand_grid(data: dict, hand: str, episode: Path, notes: list[str]) -> np.ndarray:
    """One hand's (T, 21, 21) grid: float32, NaN off-hand, finite on-hand. Values outside the
    format's range are handled as the live window handles them (``dtwm_data.pressure_quality``):
    NaN cells -> 0, slightly out of range -> clipped, a frame with +-inf or a value outside the
    clip band -> its on-hand cells 0 (the reading is unusable); each repair is a note."""
    name = keys.KEY_GRID[hand]
    if name not in data:
        raise EpisodeError(episode, keys.PRESSURE_GRIDS, "key missing", field=name)
    grid = data[name]
    if grid.ndim != 3 or grid.shape[1:] != (keys.GRID_SIZE,) * 2 or grid.dtype.kind not in "iuf":
        raise EpisodeError(episode, keys.PRESSURE_GRIDS,
                           f"expected numeric (T, 21, 21), got {grid.dtype} {grid.shape}",
                           field=name)
    grid = grid.astype(np.float32)
    onhand = layout(hand).onhand
    finite = np.isfinite(grid)
    if not finite[:, onhand].any():
        raise EpisodeError(episode, keys.PRESSURE_GRIDS, "no finite on-hand value (NaN-only grid)",
                           field=name)
    dead = onhand & ~finite.any(axis=0)
    if dead.any():
        raise EpisodeError(episode, keys.PRESSURE_GRIDS,
                           f"{int(dead.sum())} on-hand cells are NaN in every frame: the grid does "
                           f"not match the {hand} glove map", field=name)
    where = f"{keys.PRESSURE_GRIDS} field {name!r}"  # a note names its file, as an error does
    stray = int((finite & ~onhand).any(axis=0).sum())
    if stray:
        notes.append(f"{where}: {stray} off-hand cells carried values; set to NaN")
    m = classify(grid, onhand)  # masks (T, 21, 21)
    rejected = (m["inf"] | m["out_of_band"]).any(axis=(1, 2))  # (T,)
    if m["nan"].any():
        notes.append(f"{where}: {int(m['nan'].sum())} on-hand cell-frames were NaN; set to 0")
    if rejected.any():
        bad = grid[m["inf"] | m["out_of_band"]]
        notes.append(f"{where}: {int(rejected.sum())} frames had +-inf or values outside "
                     f"{list(CLIP_BAND)} ({int(np.isinf(bad).sum())} inf cells, finite range "
                     f"{_finite_range(bad)}); their on-hand cells set to 0")
    clip = m["clip"] & ~rejected[:, None, None]
    if clip.any():
        notes.append(f"{where}: {int(clip.sum())} on-hand cell-frames slightly outside "
                     f"{list(VALID_RANGE)} (range {_finite_range(grid[clip])}); clipped")
    grid = clean(grid, onhand)
    grid[rejected] = np.where(onhand, np.float32(0), np.float32(np.nan))
    return grid


def _finite_range(values: np.ndarray) -> str:
    v = values[np.isfinite(values)]
    return f"[{v.min():.4g}, {v.max():.4g}]" if v.size else "none"


def _read_grids(episode: Path, notes: list[str]) -> tuple[np.ndarray, dict[str, Any]]:
    """pressure_grids.npz -> ((T, 2, 21, 21) float32, the other keys as plain values)."""
    data = _load_npz(episode)
    left, right = (_hand_grid(data, h, episode, notes) for h in keys.HANDS)
    if left.shape[0] != right.shape[0]:
        raise EpisodeError(episode, keys.PRESSURE_GRIDS,
                           f"{keys.KEY_GRID['left']} has {left.shape[0]} frames but "
                           f"{keys.KEY_GRID['right']} has {right.shape[0]}")
    t = left.shape[0]
    meta = {k: _scalar(v) for k, v in data.items() if k not in keys.KEY_GRID.values()}
    if keys.KEY_NUM_FRAMES in meta and int(meta[keys.KEY_NUM_FRAMES]) != t:
        raise EpisodeError(episode, keys.PRESSURE_GRIDS,
                           f"says {meta[keys.KEY_NUM_FRAMES]} frames but the grids have {t}",
                           field=keys.KEY_NUM_FRAMES)
    if keys.KEY_GRID_SIZE in meta and int(np.ravel(meta[keys.KEY_GRID_SIZE])[0]) != keys.GRID_SIZE:
        raise EpisodeError(episode, keys.PRESSURE_GRIDS, f"must be {keys.GRID_SIZE}",
                           field=keys.KEY_GRID_SIZE)
    return np.stack([left, right], axis=1), meta  # (T, 2, 21, 21)


def _hand_vectors(rows: list, key: str, width: int) -> np.ndarray | None:
    """Per-row ``key`` vectors of ``width`` numbers -> (T, width) float64, None if any is bad."""
    try:
        arr = np.asarray([row[key] for row in rows], dtype=np.float64)
    except (KeyError, TypeError, ValueError):
        return None
    return arr if arr.shape == (len(rows), width) else None


def _quats(rows: list) -> np.ndarray:
    """(T, 2, 4) float32 quaternions as stored (order unconfirmed), NaN where a row lacks one."""
    out = np.full((len(rows), 2, 4), np.nan, dtype=np.float32)
    for h, hand in enumerate(keys.HANDS):
        key = keys.KEY_QUAT[hand]
        for i, row in enumerate(rows):
            try:
                q = np.asarray(row.get(key), dtype=np.float32)
            except (TypeError, ValueError):
                continue
            if q.shape == (4,):
                out[i, h] = q
    return out


def _read_jq(episode: Path, notes: list[str], load_raw: bool):
    """jq_pressure.json -> (ts (T,) float64, raw (T, 2, 256) int16 or None, quat (T, 2, 4))."""
    rows = read_json_rows(episode / keys.JQ_PRESSURE, episode)
    file = keys.JQ_PRESSURE
    for i, row in enumerate(rows):
        if not isinstance(row, dict):
            raise EpisodeError(episode, file, f"row {i} is not an object")
        ts = row.get(keys.KEY_TS)
        if not isinstance(ts, (int, float)) or isinstance(ts, bool) or not np.isfinite(ts):
            raise EpisodeError(episode, file, f"row {i}: missing or not a finite number",
                               field=keys.KEY_TS)
    ts = np.array([row[keys.KEY_TS] for row in rows], dtype=np.float64)
    notes.extend(f"{file}: {problem}" for problem in timestamp_problems(ts))
    idx = [row.get(keys.KEY_FRAME_INDEX) for row in rows]
    if all(v is not None for v in idx) and idx != list(range(len(rows))):
        first = next(i for i, v in enumerate(idx) if v != i)
        raise EpisodeError(episode, file, f"not 0..T-1 (row {first} has {idx[first]!r})",
                           field=keys.KEY_FRAME_INDEX)
    raw = None
    if load_raw and rows:
        hands = [_hand_vectors(rows, keys.KEY_SENSOR[h], keys.RAW_CHANNELS) for h in keys.HANDS]
        if any(h is None for h in hands):
            notes.append(f"{file}: some rows lack a 256-value sensor vector; {_RAW_NOT_LOADED}")
        else:
            raw64 = np.stack(hands, axis=1)  # (T, 2, 256)
            info = np.iinfo(np.int16)
            if np.all(np.isfinite(raw64)) and raw64.min() >= info.min and raw64.max() <= info.max:
                raw = raw64.astype(np.int16)
            else:
                notes.append(f"{file}: sensor values outside int16; {_RAW_NOT_LOADED}")
    return ts, raw, _quats(rows)


def timestamp_problems(ts: np.ndarray, max_gap: float = MAX_FRAME_GAP_S) -> list[str]:
    """What is wrong with a frame clock ``ts`` (T,): steps that are not forward (duplicates,
    jumps back) and forward steps longer than ``max_gap`` seconds; [] when none."""
    d = np.diff(np.asarray(ts, dtype=np.float64))
    out = []
    for bad, what in ((d <= 0, "not strictly increasing"), (d > max_gap, "jumps forward")):
        if bad.any():
            i = int(np.flatnonzero(bad)[0]) + 1
            out.append(f"timestamps {what} at {int(bad.sum())} frame(s), first row {i} "
                       f"({d[i - 1]:+.3f} s after row {i - 1})")
    return out


def regular_timestamps(ts: np.ndarray, period: float = 1.0 / keys.FPS,
                       max_gap: float = MAX_FRAME_GAP_S) -> tuple[np.ndarray, int]:
    """The repair of :func:`timestamp_problems`: every frame whose step from the (repaired)
    previous frame is not in (0, ``max_gap``] is re-stamped one ``period`` after it, so a
    single glitch moves one frame and a shifted tail keeps the video's own rate. Returns
    (ts, frames re-stamped)."""
    out = np.asarray(ts, dtype=np.float64).copy()
    n = 0
    for i in range(1, out.size):
        if not 0 < out[i] - out[i - 1] <= max_gap:
            out[i] = out[i - 1] + period
            n += 1
    return out, n


def _read_wilor(episode: Path) -> tuple[np.ndarray, np.ndarray, int]:
    rows = read_json_rows(episode / keys.WILOR_HANDS, episode)
    joints, valid = joint_rows_to_array(rows)
    return joints, valid, len(rows)


# ------------------------------------------------------------------------------ video
def _open_video(episode: Path) -> cv2.VideoCapture:
    path = episode / keys.CHEST_VIDEO
    if not path.is_file():
        raise EpisodeError(episode, keys.CHEST_VIDEO, "file is missing")
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        cap.release()
        raise EpisodeError(episode, keys.CHEST_VIDEO, "cannot be opened (truncated or not a video)")
    return cap


def count_video_frames(episode: str | Path) -> int:
    """Decodable frames of the episode's chest video, counted by grabbing every frame (the
    container's frame count can be wrong for truncated or variable-rate files)."""
    episode = Path(episode)
    cap = _open_video(episode)
    n = 0
    try:
        while cap.grab():
            n += 1
    finally:
        cap.release()
    return n


def _quick_video_count_ok(episode: Path, num_frames: int) -> tuple[bool, tuple[int, int]]:
    """Cheap check that the video has exactly ``num_frames`` decodable frames: the container
    count agrees, the first and last frames decode, and nothing follows the last. Returns
    (ok, (H, W))."""
    cap = _open_video(episode)
    try:
        ok, frame = cap.read()
        if not ok:
            raise EpisodeError(episode, keys.CHEST_VIDEO, "frame 0 cannot be decoded")
        hw = frame.shape[:2]
        if int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) != num_frames:
            return False, hw
        if num_frames > 1:
            cap.set(cv2.CAP_PROP_POS_FRAMES, num_frames - 1)
            ok, last = cap.read()
            if not ok or last.shape[:2] != hw:
                return False, hw
        return not cap.grab(), hw
    finally:
        cap.release()


def _check_video(episode: Path, num_frames: int, full: bool) -> tuple[int, tuple[int, int]]:
    ok, hw = (False, None) if full else _quick_video_count_ok(episode, num_frames)
    if not ok:
        n = count_video_frames(episode)
        if n != num_frames:
            raise EpisodeError(episode, keys.CHEST_VIDEO, f"has {n} decodable frames but "
                               f"{keys.PRESSURE_GRIDS} has {num_frames}")
        if hw is None:
            hw = _quick_video_count_ok(episode, num_frames)[1]
    return num_frames, hw


# ------------------------------------------------------------------------------ episode
@dataclass
class Episode:
    """One episode's streams, frame-aligned; video frames are read on demand."""

    path: Path
    """The episode folder."""
    scene: str
    """Scene folder name (Home, Office, ...)."""
    task: str
    """Task folder name, underscores kept."""
    start_time: datetime
    """Start time from the folder name (naive, millisecond precision)."""
    ts: np.ndarray
    """(T,) float64 epoch seconds per frame (jq_pressure.json ``ts``)."""
    pressure: np.ndarray
    """(T, 2, 21, 21) float32 normalised pressure, NaN off-hand, hands in keys.HANDS order."""
    raw: np.ndarray | None
    """(T, 2, 256) int16 raw glove bytes, or None when not loaded or irregular."""
    joints: np.ndarray
    """(T, 2, 21, 3) float32 WiLoR joints in the camera frame, NaN where invalid."""
    joints_valid: np.ndarray
    """(T, 2) bool validity per the paper, before gap filling."""
    quat: np.ndarray | None = None
    """(T, 2, 4) float32 glove quaternions as stored (order unconfirmed), NaN where missing."""
    grid_meta: dict[str, Any] = field(default_factory=dict)
    """The other keys of pressure_grids.npz (tactile_max, bend_max, baseline flags, ...)."""
    video_hw: tuple[int, int] | None = None
    """(H, W) of the chest video when it was checked, else None."""
    notes: list[str] = field(default_factory=list)
    """Irregularities that were tolerated while reading, each naming its file: repairs of the
    pressure grids, timestamp problems (:func:`timestamp_problems`), raw vectors not loaded."""

    @property
    def defects(self) -> list[str]:
        """The notes about data a bag or clip carries (grid repairs, timestamps) -- what
        ``dtwm bag`` refuses unless ``--allow-repairs``; the others (raw glove vectors not
        loaded) concern data nothing downstream reads."""
        return [n for n in self.notes if _RAW_NOT_LOADED not in n]

    @property
    def num_frames(self) -> int:
        return int(self.pressure.shape[0])

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def episode_id(self) -> str:
        """``Scene/task/folder``: unique within a corpus."""
        return f"{self.scene}/{self.task}/{self.path.name}"

    @property
    def instruction(self) -> str:
        return keys.instruction_for_task(self.task)

    def count_frames(self) -> int:
        """Decodable chest-video frames, by decoding (see :func:`count_video_frames`)."""
        return count_video_frames(self.path)

    def iter_frames(self, start: int = 0, stop: int | None = None,
                    seek: bool = True) -> Iterator[np.ndarray]:
        """Yield (H, W, 3) uint8 RGB frames ``start .. stop-1`` decoding sequentially.

        ``seek`` jumps to ``start`` through the container index; ``seek=False`` decodes from
        frame 0, for files whose index is not trustworthy.
        """
        stop = self.num_frames if stop is None else stop
        if not 0 <= start <= stop <= self.num_frames:
            raise ValueError(
                f"frames [{start}, {stop}) outside 0..{self.num_frames} of {self.path}")
        cap = _open_video(self.path)
        try:
            # A seek the backend cannot honour exactly falls back to decoding from frame 0.
            if start and seek and not (cap.set(cv2.CAP_PROP_POS_FRAMES, start)
                                       and int(cap.get(cv2.CAP_PROP_POS_FRAMES)) == start):
                cap.release()
                cap = _open_video(self.path)
                seek = False
            if start and not seek:
                for i in range(start):
                    if not cap.grab():
                        raise EpisodeError(self.path, keys.CHEST_VIDEO,
                                           f"frame {i} cannot be decoded")
            for i in range(start, stop):
                ok, frame = cap.read()
                if not ok:
                    raise EpisodeError(self.path, keys.CHEST_VIDEO, f"frame {i} cannot be decoded")
                yield cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)
        finally:
            cap.release()

    def read_frames(self, start: int = 0, stop: int | None = None, seek: bool = True) -> np.ndarray:
        """Frames ``start .. stop-1`` as (n, H, W, 3) uint8 RGB (480 x 640 in the corpus)."""
        frames = list(self.iter_frames(start, stop, seek))
        if not frames:
            h, w = self.video_hw or (keys.CAMERA_H, keys.CAMERA_W)
            return np.zeros((0, h, w, 3), dtype=np.uint8)
        if len({f.shape for f in frames}) != 1:
            raise EpisodeError(self.path, keys.CHEST_VIDEO, "frame size changes within the video")
        return np.stack(frames)


def _check_count(episode: Path, file: str, n: int, num_frames: int) -> None:
    if n != num_frames:
        raise EpisodeError(episode, file,
                           f"has {n} rows but {keys.PRESSURE_GRIDS} has {num_frames} frames")


def read_episode(path: str | Path, *, check_video: bool = True, full_video_check: bool = False,
                 load_raw: bool = True, require_video: bool = True) -> Episode:
    """Read one episode folder; raises :class:`EpisodeError` on any unusable file.

    ``check_video`` verifies that the chest video has as many frames as the grids: cheaply
    (container count, last frame decodes, nothing after it), falling back to decoding every
    frame when that disagrees; ``full_video_check`` always decodes every frame. ``load_raw``
    False skips the raw glove vectors. ``require_video`` False (with ``check_video`` False)
    reads an episode without its chest video (the hand and glove streams only, e.g. a
    ``video=False`` synthetic corpus for the motion layer).
    """
    path = Path(path)
    if not path.is_dir():
        raise EpisodeError(path, ".", "episode folder does not exist")
    scene, task, start = parse_episode_path(path)
    notes: list[str] = []
    pressure, meta = _read_grids(path, notes)
    t = pressure.shape[0]
    ts, raw, quat = _read_jq(path, notes, load_raw)
    _check_count(path, keys.JQ_PRESSURE, ts.shape[0], t)
    joints, valid, n_wilor = _read_wilor(path)
    _check_count(path, keys.WILOR_HANDS, n_wilor, t)
    hw = None
    if check_video or full_video_check:
        _, hw = _check_video(path, t, full_video_check)
    elif require_video and not (path / keys.CHEST_VIDEO).is_file():
        raise EpisodeError(path, keys.CHEST_VIDEO, "file is missing")
    return Episode(path=path, scene=scene, task=task, start_time=start, ts=ts, pressure=pressure,
                   raw=raw, joints=joints, joints_valid=valid, quat=quat, grid_meta=meta,
                   video_hw=hw, notes=notes)


def iter_episodes(paths: Iterable[str | Path] | str | Path, **kwargs
                  ) -> Iterator[tuple[Path, Episode | None, EpisodeError | None]]:
    """Read many episodes, never stopping at a bad one: yields (path, episode, None) or
    (path, None, error). ``paths`` is a list of folders or a corpus root; ``kwargs`` go to
    :func:`read_episode`."""
    if isinstance(paths, (str, Path)):
        paths = find_episodes(paths)
    for p in paths:
        try:
            yield Path(p), read_episode(p, **kwargs), None
        except EpisodeError as exc:
            yield Path(p), None, exc

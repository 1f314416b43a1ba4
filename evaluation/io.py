"""Clips on disk for scoring: predictions and ground truth.

Prediction folder (``dtwm score --pred DIR``): one file per clip, ``DIR/<clip_id>.npz`` or
``DIR/<clip_id>.mp4`` (clip ids may contain ``/``: the file then lies in sub-folders).

* ``.npz``: ``frames`` (N, H, W, 3) uint8 RGB, any resolution (resized bilinearly to the
  scored resolution), and optionally ``first_frame`` (int): the clip frame index of
  ``frames[0]``. Without it the frames are taken to end the 49-frame clip (first frame
  49 - N: 36 predicted frames start at 13; a 49-frame file is the whole clip).
* ``.mp4``: the same frames as a video, with the same end-aligned rule (mp4 is lossy:
  prefer npz for scores that are reported).

Ground truth (``--gt DIR``) is either a clip cache (a folder with ``manifest.json``, read with
``dtwm_data.clips.ClipStore``; the skeleton is rendered from its joints) or a folder of
``<clip_id>.npz`` files with ``frames`` (49, H, W, 3) uint8 RGB and, for the hand metrics,
either ``skeleton`` (49, H, W, 3) uint8 (a render on black, left red, right green) or ``joints``
(49, 2, 21, 3) + ``joints_valid`` (49, 2) (rendered with the WiLoR default camera), and
optionally ``centroids`` (49, 2, 2) normalised (y, x) + ``centroid_valid`` (49, 2) (else
recovered from the render). :func:`save_ground_truth` and :func:`save_prediction` write them.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, Sequence

import numpy as np

from dtwm_data import keys
from dtwm_data.video_io import read_video

PRED_SUFFIXES = (".npz", ".mp4")


def _clip_errors() -> tuple[type[BaseException], ...]:
    errors: tuple[type[BaseException], ...] = (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile)
    try:
        from dtwm_data.clips import ClipError
    except ImportError:  # the clip cache reader is optional for npz ground truth
        return errors
    return errors + (ClipError,)


CLIP_ERRORS = _clip_errors()
"""Exceptions that mean 'this clip's files are bad': corpus-level loops skip and report them."""


@dataclass
class PredictedClip:
    """Frames of one predicted clip and where they sit in the 49-frame clip."""

    clip_id: str
    frames: np.ndarray
    """(N, H, W, 3) uint8 RGB."""
    first_frame: int
    """Clip frame index of ``frames[0]``."""
    path: Path | None = None

    def window(self, start: int, stop: int) -> np.ndarray:
        """Clip frames [start, stop) of the prediction; error naming the file if not covered."""
        lo, hi = start - self.first_frame, stop - self.first_frame
        if lo < 0 or hi > len(self.frames):
            raise ValueError(
                f"{self.path or self.clip_id}: holds clip frames {self.first_frame}.."
                f"{self.first_frame + len(self.frames) - 1}, scoring needs {start}..{stop - 1}"
            )
        return self.frames[lo:hi]


@dataclass
class GroundTruthClip:
    """Ground truth of one clip: frames, the skeleton render and the hand locations."""

    clip_id: str
    frames: np.ndarray
    """(49, H, W, 3) uint8 RGB."""
    skeleton: np.ndarray | None = None
    """(49, H, W, 3) uint8 skeleton render on black, or None (no hand metrics)."""
    centroids: np.ndarray | None = None
    """(49, 2, 2) normalised (y, x) hand locations (``dtwm_data.skeleton.hand_centroids``)."""
    centroid_valid: np.ndarray | None = None
    """(49, 2) bool."""

    def __post_init__(self):
        f = self.frames
        if f.ndim != 4 or f.shape[-1] != 3 or f.dtype != np.uint8:
            raise ValueError(f"ground truth {self.clip_id}: frames must be (T, H, W, 3) uint8, got {f.shape} {f.dtype}")
        if self.skeleton is not None and self.skeleton.shape != f.shape:
            raise ValueError(f"ground truth {self.clip_id}: skeleton {self.skeleton.shape} != frames {f.shape}")
        if self.centroids is None and self.skeleton is not None:
            from dtwm_data.skeleton import hand_centroids

            self.centroids, self.centroid_valid = hand_centroids(self.skeleton)
        if self.centroids is not None and self.centroids.shape != (len(f), 2, 2):
            raise ValueError(f"ground truth {self.clip_id}: centroids must be ({len(f)}, 2, 2)")


# ----------------------------------------------------------------------------- video io
def _open_npz(path: Path):
    """np.load of an npz file; a damaged or foreign file raises ValueError naming it."""
    try:
        z = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as e:
        raise ValueError(f"{path}: not a readable .npz file ({type(e).__name__})") from e
    if not isinstance(z, np.lib.npyio.NpzFile):
        raise ValueError(f"{path}: holds a single array, expected an .npz archive with 'frames'")
    return z


def _check_frames(frames: np.ndarray, where: str) -> np.ndarray:
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8:
        raise ValueError(f"{where}: 'frames' must be (N, H, W, 3) uint8 RGB, got {frames.shape} {frames.dtype}")
    return frames


# --------------------------------------------------------------------------- predictions
def prediction_path(pred_dir: str | Path, clip_id: str) -> Path | None:
    """The prediction file of ``clip_id`` (npz preferred over mp4), None when absent."""
    for suffix in PRED_SUFFIXES:
        p = Path(pred_dir) / f"{clip_id}{suffix}"
        if p.is_file():
            return p
    return None


def list_predictions(pred_dir: str | Path) -> list[str]:
    """Clip ids with a prediction file under ``pred_dir`` (sorted)."""
    root = Path(pred_dir)
    if not root.is_dir():
        raise FileNotFoundError(f"prediction folder {root} does not exist")
    ids = {p.relative_to(root).with_suffix("").as_posix() for s in PRED_SUFFIXES for p in root.rglob(f"*{s}")}
    return sorted(ids)


def save_prediction(pred_dir: str | Path, clip_id: str, frames: np.ndarray, first_frame: int | None = None) -> Path:
    """Write ``<pred_dir>/<clip_id>.npz`` (``frames`` and ``first_frame``; default end-aligned)."""
    frames = _check_frames(frames, f"prediction {clip_id}")
    first = keys.CLIP_FRAMES - len(frames) if first_frame is None else int(first_frame)
    path = Path(pred_dir) / f"{clip_id}.npz"
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, frames=frames, first_frame=np.int64(first))
    tmp.replace(path)  # atomic: a killed run never leaves a half-written prediction
    return path


def load_prediction(pred_dir: str | Path, clip_id: str) -> PredictedClip:
    """Read the prediction of ``clip_id``; errors name the file and the field."""
    path = prediction_path(pred_dir, clip_id)
    if path is None:
        raise FileNotFoundError(f"no prediction {clip_id}.npz or .mp4 under {pred_dir}")
    if path.suffix == ".npz":
        with _open_npz(path) as z:
            if "frames" not in z:
                raise ValueError(f"{path}: no 'frames' array (has {sorted(z.files)})")
            frames = _check_frames(z["frames"], str(path))
            first = int(z["first_frame"]) if "first_frame" in z else keys.CLIP_FRAMES - len(frames)
    else:
        frames = read_video(path)
        first = keys.CLIP_FRAMES - len(frames)
    if first < 0:
        raise ValueError(f"{path}: {len(frames)} frames with first_frame {first} exceed one clip")
    return PredictedClip(clip_id, frames, first, path)


# -------------------------------------------------------------------------- ground truth
class GroundTruthSource(Protocol):
    def clip_ids(self, split: str | None = None) -> list[str]: ...

    def load(self, clip_id: str) -> GroundTruthClip: ...


def render_clip_skeleton(joints: np.ndarray, valid: np.ndarray, hw: tuple[int, int], cam=None) -> np.ndarray:
    """Skeleton render of a clip's joints at ``hw`` (``cam`` default: the WiLoR default camera
    of a 480x640 video, as the clip cache uses)."""
    from dtwm_data.skeleton import Pinhole, render_skeletons

    return render_skeletons(joints, valid, cam or Pinhole.wilor_default(), tuple(hw))


def save_ground_truth(gt_dir: str | Path, clip_id: str, frames: np.ndarray, **arrays: np.ndarray) -> Path:
    """Write ``<gt_dir>/<clip_id>.npz`` with ``frames`` and any of ``skeleton``, ``joints``,
    ``joints_valid``, ``centroids``, ``centroid_valid``."""
    allowed = {"skeleton", "joints", "joints_valid", "centroids", "centroid_valid"}
    if set(arrays) - allowed:
        raise ValueError(f"unknown ground-truth arrays {sorted(set(arrays) - allowed)}")
    path = Path(gt_dir) / f"{clip_id}.npz"
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, frames=_check_frames(frames, f"ground truth {clip_id}"),
             **{k: v for k, v in arrays.items() if v is not None})
    return path


class NpzGroundTruth:
    """A folder of ``<clip_id>.npz`` ground-truth files (format in the module docstring)."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        if not self.root.is_dir():
            raise FileNotFoundError(f"ground-truth folder {self.root} does not exist")

    def clip_ids(self, split: str | None = None) -> list[str]:
        if split is not None:
            raise ValueError(f"{self.root} is not a clip cache: it has no splits (drop --split)")
        return sorted(p.relative_to(self.root).with_suffix("").as_posix() for p in self.root.rglob("*.npz"))

    def load(self, clip_id: str) -> GroundTruthClip:
        path = self.root / f"{clip_id}.npz"
        if not path.is_file():
            raise FileNotFoundError(f"no ground truth {path}")
        with _open_npz(path) as z:
            if "frames" not in z:
                raise ValueError(f"{path}: no 'frames' array")
            frames = _check_frames(z["frames"], str(path))
            skeleton = z["skeleton"] if "skeleton" in z else None
            if skeleton is None and "joints" in z:
                if "joints_valid" not in z:
                    raise ValueError(f"{path}: 'joints' without 'joints_valid'")
                skeleton = render_clip_skeleton(z["joints"], z["joints_valid"], frames.shape[1:3])
            cen = z["centroids"] if "centroids" in z else None
            cval = z["centroid_valid"] if "centroid_valid" in z else None
        if (cen is None) != (cval is None):
            raise ValueError(f"{path}: 'centroids' and 'centroid_valid' come together")
        return GroundTruthClip(clip_id, frames, skeleton, cen, cval)


class ClipCacheGroundTruth:
    """Ground truth from a clip cache (``dtwm_data.clips.ClipStore``) and its split lists."""

    def __init__(self, root: str | Path):
        from dtwm_data.clips import ClipStore
        from dtwm_data.skeleton import Pinhole

        self.root = Path(root)
        self.store = ClipStore(self.root)
        cam = (self.store.manifest.get("config") or {}).get("camera")
        # the cache's own projection, so the render matches its stored centroids
        self.camera = Pinhole(**cam) if isinstance(cam, dict) else None

    def clip_ids(self, split: str | None = None) -> list[str]:
        return list(self.store.clip_ids) if split is None else self.store.split(split)

    def sample(self, clip_id: str):
        return self.store[clip_id]

    def load(self, clip_id: str) -> GroundTruthClip:
        return ground_truth_from_sample(self.store[clip_id], self.camera)


def ground_truth_from_sample(sample, cam=None) -> GroundTruthClip:
    """A ``ClipSample`` -> :class:`GroundTruthClip` (skeleton rendered from its joints)."""
    video = np.asarray(sample.video)
    skeleton = render_clip_skeleton(sample.joints, sample.joints_valid, video.shape[1:3], cam)
    return GroundTruthClip(
        sample.clip_id, video, skeleton, np.asarray(sample.centroids), np.asarray(sample.centroid_valid, dtype=bool)
    )


def is_clip_cache(path: str | Path) -> bool:
    return (Path(path) / keys.CLIP_MANIFEST).is_file()


def open_ground_truth(path: str | Path) -> GroundTruthSource:
    """A clip cache when ``path`` holds ``manifest.json``, else a folder of npz files."""
    return ClipCacheGroundTruth(path) if is_clip_cache(path) else NpzGroundTruth(path)


def missing_predictions(pred_dir: str | Path, clip_ids: Sequence[str]) -> list[str]:
    return [c for c in clip_ids if prediction_path(pred_dir, c) is None]

"""Clip planner, clip cache writer and reader (paper, appendix "Dataset and preprocessing", Clips).

Every episode is cut into contiguous, non-overlapping 49-frame clips from frame 0 (a tail
shorter than a clip is dropped; an episode shorter than one clip is skipped and reported). The
cache stores, per clip, the chest video resized to 320 x 432 (H x W) and the numeric arrays the
model eats (``keys.CLIP_KEY_*``): pressure (49, 2, 21, 21) float16 with off-hand cells 0, the
on-hand mask, gap-filled joints and their validity, hand centroids recovered from the skeleton
rendered at cache resolution, region positions (49, 2, 6, 3), timestamps.

Joint filling is causal where the model observes: frames 0..K (``observed_k``) of a
clip are filled exactly as the node fills a window ending at K (``joints.fill_until``, the rule
of ``joints.fill_observed``), from detections at or before K only, so a clip whose frame K falls
in a detection gap has no hand at K, as online. The frames after K are ground truth for scoring
and training targets; they are filled from the whole episode (``joints.fill_gaps``), the best
estimate of where the hand was, which no input of the model reads.

Storage layout (``<cache>/``)::

    manifest.json                                   every clip and every skipped episode
    clips/<scene>/<task>/<episode>/episode.json     the episode's record (resume, manifest rebuild)
    clips/<scene>/<task>/<episode>/<NNN>/video.mp4  49 frames, MPEG-4 Part 2, 30 fps
    clips/<scene>/<task>/<episode>/<NNN>/arrays.npz compressed arrays
    splits/<name>.txt                               written by ``dtwm splits``

The clip id is ``<scene>/<task>/<episode>/<NNN>``, which is also the clip's folder under
``clips/``. Why one mp4 per clip rather than one per episode with frame offsets: the clip is the
unit every consumer reads (training samples clips at random, evaluation reads lists of clips),
and a per-clip file decodes exactly its 49 frames starting at a key frame, whereas reading clip
k of a per-episode file means either decoding from the start (on average ~560 frames for the
corpus's ~1,130-frame episodes) or trusting container seeking, which OpenCV does inexactly for
inter-coded streams. The video stays compressed: ~0.17 MB of mp4 plus ~0.04 MB of arrays per
synthetic clip (real footage compresses less), so ~9 GB at that rate for the corpus's 43,604
clips instead of ~890 GB of raw frames. 87k small files in ~1,926 episode folders
(tens of entries each) are cheap for any local or network file system, a damaged clip costs only
itself, and each episode is written to a temporary folder and renamed when complete, so an
interrupted run resumes at the next unfinished episode and a half-written episode is never read.
"""

from __future__ import annotations

import contextlib
import json
import shutil
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Iterator, Sequence

import cv2
import numpy as np

from . import keys
from .channels import onhand_mask
from .config_base import ConfigBase, check_fields
from .episode import Episode, EpisodeError, find_episodes, parse_episode_path, read_episode
from .errors import SubjectError
from .joints import fill_gaps, fill_until
from .jsondoc import read_format_doc
from .skeleton import Pinhole, hand_centroids, region_positions, render_skeletons
from .video_io import read_video, write_video

MANIFEST_FORMAT = "dtwm_clip_cache"
MANIFEST_VERSION = 1
_PARTIAL = ".partial"
# The cache is a downscale (480x640 -> 320x432), where area averaging avoids aliasing.
_INTERPOLATION = {"area": cv2.INTER_AREA, "linear": cv2.INTER_LINEAR}


class ClipError(SubjectError):
    """A clip of the cache that cannot be read; ``str()`` names the clip and the file."""

    def __init__(self, clip: str, file: str | Path, reason: str):
        self.clip, self.file = clip, str(file)
        super().__init__(f"clip {clip}: {self.file}", reason)


# ------------------------------------------------------------------------------ config
@dataclass
class ClipConfig(ConfigBase):
    """How clips are cut and stored."""

    clip_frames: int = keys.CLIP_FRAMES
    """Frames per clip (49)."""
    cache_h: int = keys.CACHE_H
    """Stored frame height (320)."""
    cache_w: int = keys.CACHE_W
    """Stored frame width (432)."""
    camera: Pinhole | None = None
    """Projection of the joints; None = WiLoR's full-image default for each episode's video size."""
    max_gap: int = keys.MAX_INTERP_GAP
    """Joint gaps of at most this many frames are interpolated."""
    observed_k: int = keys.OBSERVED_K
    """Last observed frame of a clip: frames 0..K are filled causally (from detections at or
    before K, the node's rule), the later ones from the whole episode (scoring only)."""
    fourcc: str = "mp4v"
    """Video codec; ``mp4v`` (MPEG-4 Part 2) is what OpenCV's pip wheels can write."""
    fps: float = keys.FPS
    """Container frame rate (the frames are consecutive 30 fps samples)."""
    interpolation: str = "area"
    """Frame resizing: ``area`` (anti-aliased, the default) or ``linear`` (~3x faster resize,
    ~25% more clips/s, slight aliasing)."""

    def __post_init__(self):
        rules = {"clip_frames": (self.clip_frames >= 1, "must be >= 1"),
                 "cache_h": (self.cache_h >= 8, "must be >= 8"), "cache_w": (self.cache_w >= 8, "must be >= 8"),
                 "fourcc": (len(self.fourcc) == 4, "must be 4 characters"),
                 "interpolation": (self.interpolation in _INTERPOLATION, f"must be one of {sorted(_INTERPOLATION)}"),
                 "max_gap": (self.max_gap >= 0, "must be >= 0"), "fps": (self.fps > 0, "must be positive"),
                 "observed_k": (0 <= self.observed_k < self.clip_frames, "must be in [0, clip_frames)")}
        check_fields(self, rules)

    @property
    def cache_hw(self) -> tuple[int, int]:
        return (self.cache_h, self.cache_w)

    def fingerprint(self) -> dict:
        """What makes two caches interchangeable (an episode written otherwise is redone)."""
        return self.to_dict()


def plan_clips(num_frames: int, clip_frames: int = keys.CLIP_FRAMES) -> list[int]:
    """Start frames of the contiguous, non-overlapping clips of an episode: 0, 49, 98, ...;
    the tail shorter than a clip is dropped, so an episode shorter than one clip has none."""
    if clip_frames < 1:
        raise ValueError(f"clip_frames must be >= 1, got {clip_frames}")
    return list(range(0, max(0, num_frames - clip_frames + 1), clip_frames))


def clip_id(episode_id: str, index: int) -> str:
    return f"{episode_id}/{index:03d}"


# ------------------------------------------------------------------------------ writing
def _write_video(path: Path, frames: Sequence[np.ndarray], config: ClipConfig) -> None:
    """RGB frames (H, W, 3) at cache size -> compressed mp4."""
    write_video(path, frames, config.fps, config.fourcc, (config.cache_h, config.cache_w))


def _resize(frame: np.ndarray, config: ClipConfig) -> np.ndarray:
    if frame.shape[:2] == config.cache_hw:
        return frame
    return cv2.resize(frame, (config.cache_w, config.cache_h), interpolation=_INTERPOLATION[config.interpolation])


def clip_joints(ep: Episode, start: int, joints: np.ndarray, valid: np.ndarray,
                config: ClipConfig) -> tuple[np.ndarray, np.ndarray]:
    """(49, 2, 21, 3) joints and (49, 2) validity of the clip starting at ``start``: frames
    0..K filled causally from the raw detections, the rest taken from ``joints`` / ``valid``
    (the whole-episode fill)."""
    sl = slice(start, start + config.clip_frames)
    j, v = joints[sl].copy(), valid[sl].copy()
    end = start + config.observed_k
    j[:config.observed_k + 1], v[:config.observed_k + 1] = fill_until(
        ep.joints, ep.joints_valid, start, end, config.max_gap)
    return j, v


def clip_arrays(ep: Episode, start: int, joints: np.ndarray, valid: np.ndarray, cam: Pinhole,
                config: ClipConfig) -> dict[str, np.ndarray]:
    """The numeric arrays of the clip starting at ``start``; ``joints`` / ``valid`` are the
    whole-episode fill (used after K only, see :func:`clip_joints`)."""
    sl = slice(start, start + config.clip_frames)
    j, v = clip_joints(ep, start, joints, valid, config)  # (49, 2, 21, 3), (49, 2)
    render = render_skeletons(j, v, cam, config.cache_hw)  # (49, H, W, 3)
    centroids, centroid_valid = hand_centroids(render)
    return {
        keys.CLIP_KEY_PRESSURE: np.nan_to_num(ep.pressure[sl], nan=0.0).astype(np.float16),
        keys.CLIP_KEY_ONHAND: onhand_mask(),
        keys.CLIP_KEY_JOINTS: j.astype(np.float32),
        keys.CLIP_KEY_JOINTS_VALID: v.astype(bool),
        keys.CLIP_KEY_CENTROIDS: centroids.astype(np.float32),
        keys.CLIP_KEY_CENTROID_VALID: centroid_valid.astype(bool),
        keys.CLIP_KEY_REGIONS: region_positions(j, v, cam, config.cache_hw).astype(np.float32),
        keys.CLIP_KEY_TIMESTAMPS: ep.ts[sl].astype(np.float64),
    }


def _episode_dir(root: Path, episode_id: str) -> Path:
    return root / keys.CLIP_DIR / episode_id


def _read_record(ep_dir: Path) -> dict | None:
    try:
        return json.loads((ep_dir / keys.CLIP_EPISODE_RECORD).read_text())
    except (OSError, ValueError):
        return None


def _clip_entries(ep: Episode, starts: list[int]) -> list[dict]:
    return [
        {
            "id": clip_id(ep.episode_id, k),
            "episode": ep.episode_id,
            "scene": ep.scene,
            "task": ep.task,
            "start_frame": int(s),
            "instruction": keys.instruction_for_task(ep.task),
            "start_time": float(ep.ts[s]),
        }
        for k, s in enumerate(starts)
    ]


def write_episode_clips(ep: Episode, out_root: str | Path, config: ClipConfig) -> dict:
    """Write every clip of one read episode into the cache; returns its episode record.

    Raises :class:`EpisodeError` (too short, undecodable frame); the episode's folder is then
    left untouched (written to a temporary folder, renamed only when complete).
    """
    starts = plan_clips(ep.num_frames, config.clip_frames)
    if not starts:
        raise EpisodeError(ep.path, keys.PRESSURE_GRIDS,
                           f"{ep.num_frames} frames is shorter than one {config.clip_frames}-frame clip")
    final = _episode_dir(Path(out_root), ep.episode_id)
    tmp = final.with_name(final.name + _PARTIAL)
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    try:
        h, w = ep.video_hw or (keys.CAMERA_H, keys.CAMERA_W)
        cam = config.camera or Pinhole.wilor_default(width=w, height=h)
        # whole episode: the frames after K of each clip (clip_joints fills 0..K causally)
        joints, valid = fill_gaps(ep.joints, ep.joints_valid, config.max_gap)
        frames = ep.iter_frames(0, starts[-1] + config.clip_frames)  # one sequential decode
        for k, s in enumerate(starts):
            with _names_file(ep, keys.CHEST_VIDEO, f"frames {s}..{s + config.clip_frames - 1}"):
                clip = [_resize(next(frames), config) for _ in range(config.clip_frames)]
            cdir = tmp / f"{k:03d}"
            cdir.mkdir()
            _write_video(cdir / keys.CLIP_VIDEO, clip, config)
            with _names_file(ep, keys.PRESSURE_GRIDS, f"clip {k:03d} arrays"):
                arrays = clip_arrays(ep, s, joints, valid, cam, config)
            np.savez_compressed(cdir / keys.CLIP_ARRAYS, **arrays)
        frames.close()
        record = {
            "episode": ep.episode_id, "scene": ep.scene, "task": ep.task,
            "start_time": ep.start_time.isoformat(timespec="milliseconds"),
            "source": str(ep.path), "num_frames": ep.num_frames, "notes": list(ep.notes),
            "config": config.fingerprint(), "clips": _clip_entries(ep, starts),
            "world_version": source_world_version(ep.path),
        }
        (tmp / keys.CLIP_EPISODE_RECORD).write_text(json.dumps(record, indent=1) + "\n")
        shutil.rmtree(final, ignore_errors=True)
        tmp.rename(final)
        return record
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


@contextlib.contextmanager
def _names_file(ep: Episode, file: str, what: str):
    """Re-raise a ValueError / cv2.error of the block as an EpisodeError naming ``file``: the
    reader let the content through, but it cannot be cut (``dtwm clips`` names the file)."""
    try:
        yield
    except (ValueError, cv2.error) as exc:
        raise EpisodeError(ep.path, file, f"{what}: {type(exc).__name__}: {exc}") from exc


def source_world_version(episode: str | Path) -> int | None:
    """The synthetic world version of an episode folder ``dtwm synth`` wrote (its events file),
    None for a real episode; a cached episode of another version is redone."""
    from .synth_events import EVENTS_FILE

    try:
        return int(json.loads((Path(episode) / EVENTS_FILE).read_text())["version"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


@dataclass
class EpisodeOutcome:
    """What happened to one source episode."""

    path: str
    record: dict | None = None
    error: str | None = None
    reused: bool = False
    seconds: float = 0.0


def process_episode(path: str | Path, out_root: str | Path, config: ClipConfig,
                    overwrite: bool = False) -> EpisodeOutcome:
    """Read one episode and write its clips; never raises for a bad episode (worker entry)."""
    t0 = time.perf_counter()
    path = Path(path)
    try:
        if not overwrite:
            scene, task, _ = parse_episode_path(path)
            record = _read_record(_episode_dir(Path(out_root), f"{scene}/{task}/{path.name}"))
            if (record is not None and record.get("config") == config.fingerprint()
                    and record.get("world_version") == source_world_version(path)):
                return EpisodeOutcome(str(path), record=record, reused=True,
                                      seconds=time.perf_counter() - t0)
        record = write_episode_clips(read_episode(path, load_raw=False), out_root, config)
        return EpisodeOutcome(str(path), record=record, seconds=time.perf_counter() - t0)
    except EpisodeError as exc:
        return EpisodeOutcome(str(path), error=str(exc), seconds=time.perf_counter() - t0)
    except (ValueError, cv2.error) as exc:  # content the reader let through but cannot be cut
        return EpisodeOutcome(str(path), error=f"episode {path}: {type(exc).__name__}: {exc}",
                              seconds=time.perf_counter() - t0)


# ------------------------------------------------------------------------------ manifest
@dataclass
class CacheReport:
    """Outcome of :func:`build_clip_cache`."""

    root: Path
    num_clips: int
    num_episodes: int
    skipped: list[dict]
    reused_episodes: int
    seconds: float
    written_clips: int = 0

    @property
    def clips_per_second(self) -> float:
        """Throughput of the clips written in this run (reused episodes excluded)."""
        return self.written_clips / self.seconds if self.seconds > 0 else float("nan")


def _manifest(corpus: Path, records: list[dict], skipped: list[dict], config: ClipConfig) -> dict:
    records = sorted(records, key=lambda r: r["episode"])
    episodes = [{k: r[k] for k in ("episode", "scene", "task", "start_time", "source", "num_frames")}
                | {"num_clips": len(r["clips"]), "notes": r.get("notes", [])} for r in records]
    return {
        "format": MANIFEST_FORMAT,
        "version": MANIFEST_VERSION,
        "created": datetime.now().isoformat(timespec="seconds"),
        "corpus": str(corpus),
        "config": config.fingerprint(),
        "num_clips": sum(len(r["clips"]) for r in records),
        "num_episodes": len(records),
        "clips": [c for r in records for c in r["clips"]],
        "episodes": episodes,
        "skipped": sorted(skipped, key=lambda s: s["episode"]),
    }


def _outcomes(paths: list[Path], out: Path, config: ClipConfig, overwrite: bool,
              workers: int) -> Iterator[EpisodeOutcome]:
    if workers <= 1:
        for p in paths:
            yield process_episode(p, out, config, overwrite)
        return
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(process_episode, p, out, config, overwrite) for p in paths]
        for fut in as_completed(futures):
            yield fut.result()


def build_clip_cache(corpus: str | Path, out: str | Path, config: ClipConfig | None = None, *,
                     episodes: Sequence[str | Path] | None = None, overwrite: bool = False,
                     workers: int = 1, progress: bool = True) -> CacheReport:
    """Plan and write the clips of every episode of ``corpus`` under ``out`` and the manifest.

    Bad episodes are skipped and listed in the manifest with the reader's message; episodes
    already in the cache with the same config are reused unless ``overwrite``. ``episodes``
    restricts the run to some episode folders.
    """
    from tqdm import tqdm

    config = config or ClipConfig()
    corpus, out = Path(corpus), Path(out)
    paths = [Path(p) for p in episodes] if episodes is not None else find_episodes(corpus)
    out.mkdir(parents=True, exist_ok=True)
    records, skipped, reused, written = [], [], 0, 0
    t0 = time.perf_counter()
    bar = tqdm(total=len(paths), desc="clips", unit="ep", disable=not progress)
    for outcome in _outcomes(paths, out, config, overwrite, workers):
        if outcome.error is not None:
            skipped.append({"episode": outcome.path, "reason": outcome.error})
        else:
            records.append(outcome.record)
            reused += outcome.reused
            written += 0 if outcome.reused else len(outcome.record["clips"])
        bar.update(1)
        bar.set_postfix(clips=sum(len(r["clips"]) for r in records), skipped=len(skipped))
    bar.close()
    seconds = time.perf_counter() - t0
    manifest = _manifest(corpus, records, skipped, config)
    tmp = out / (keys.CLIP_MANIFEST + _PARTIAL)
    tmp.write_text(json.dumps(manifest, indent=1) + "\n")
    tmp.replace(out / keys.CLIP_MANIFEST)
    return CacheReport(root=out, num_clips=manifest["num_clips"], num_episodes=len(records),
                       skipped=manifest["skipped"], reused_episodes=reused, seconds=seconds,
                       written_clips=written)


def read_manifest(root: str | Path) -> dict:
    """The manifest of a clip cache; a clear error when it is missing or not ours."""
    path = Path(root) / keys.CLIP_MANIFEST
    doc = read_format_doc(path, MANIFEST_FORMAT, "manifest",
                          f"{path} not found: is {root} a clip cache? (`dtwm clips`)")
    for name in ("clips", "episodes", "skipped"):
        if not isinstance(doc.get(name), list):
            raise ValueError(f"{path}: field {name!r} missing or not a list")
    return doc


# ------------------------------------------------------------------------------ reading
@dataclass
class ClipSample:
    """One cached clip, as the model's data loader and the evaluation read it."""

    clip_id: str
    episode: str
    scene: str
    task: str
    instruction: str
    start_frame: int
    video: np.ndarray | None
    """(49, 320, 432, 3) uint8 RGB; None when loaded with ``video=False``."""
    pressure: np.ndarray
    """(49, 2, 21, 21) float16, off-hand cells 0."""
    onhand: np.ndarray
    """(2, 21, 21) bool."""
    joints: np.ndarray
    """(49, 2, 21, 3) float32 camera-frame metres, NaN = undrawn (after gap filling)."""
    joints_valid: np.ndarray
    """(49, 2) bool after gap filling."""
    centroids: np.ndarray
    """(49, 2, 2) float32 normalised (y, x) from the skeleton render; 0 where invalid."""
    centroid_valid: np.ndarray
    """(49, 2) bool."""
    regions: np.ndarray
    """(49, 2, 6, 3) float32 (x_px, y_px, valid) at cache resolution."""
    timestamps: np.ndarray
    """(49,) float64 epoch seconds."""
    extra: dict = field(default_factory=dict)
    """Manifest fields not above (start_time, ...)."""


def read_clip_video(path: str | Path, clip: str = "?", expect: tuple[int, int, int] | None = None) -> np.ndarray:
    """Decode a cached clip video -> (T, H, W, 3) uint8 RGB; ``expect`` = (T, H, W) is checked."""
    path = Path(path)
    try:
        video = read_video(path)
    except FileNotFoundError:
        raise ClipError(clip, path, "file is missing") from None
    except ValueError:
        raise ClipError(clip, path, "no decodable frame") from None
    if expect is not None and video.shape[:3] != tuple(expect):
        raise ClipError(clip, path, f"expected {expect} frames x H x W, decoded {video.shape[:3]}")
    return video


class ClipStore:
    """Read-only access to a clip cache written by :func:`build_clip_cache`."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.manifest = read_manifest(self.root)
        self._clips = {c["id"]: c for c in self.manifest["clips"]}
        self.clip_ids: list[str] = [c["id"] for c in self.manifest["clips"]]
        cfg = self.manifest.get("config", {})
        self.clip_frames = int(cfg.get("clip_frames", keys.CLIP_FRAMES))
        self.cache_hw = (int(cfg.get("cache_h", keys.CACHE_H)), int(cfg.get("cache_w", keys.CACHE_W)))

    def __len__(self) -> int:
        return len(self.clip_ids)

    def __contains__(self, clip_id: str) -> bool:
        return clip_id in self._clips

    def __getitem__(self, key: str | int) -> ClipSample:
        return self.load(self.clip_ids[key] if isinstance(key, int) else key)

    @property
    def episodes(self) -> list[dict]:
        return self.manifest["episodes"]

    @property
    def skipped(self) -> list[dict]:
        return self.manifest["skipped"]

    def meta(self, clip_id: str) -> dict:
        try:
            return self._clips[clip_id]
        except KeyError:
            raise KeyError(f"clip {clip_id!r} is not in {self.root / keys.CLIP_MANIFEST}") from None

    def clip_dir(self, clip_id: str) -> Path:
        self.meta(clip_id)
        return self.root / keys.CLIP_DIR / clip_id

    def arrays(self, clip_id: str, names: Sequence[str] | None = None) -> dict[str, np.ndarray]:
        """The clip's numeric arrays (``keys.CLIP_KEY_*``; only ``names`` if given, which
        decompresses only those) without decoding the video."""
        path = self.clip_dir(clip_id) / keys.CLIP_ARRAYS
        wanted = tuple(names) if names is not None else _ARRAY_KEYS
        try:
            with np.load(path, allow_pickle=False) as npz:
                data = {k: npz[k] for k in wanted if k in npz.files}
        except FileNotFoundError:
            raise ClipError(clip_id, path, "file is missing") from None
        except Exception as exc:  # zipfile/numpy raise several unrelated types on damage
            raise ClipError(clip_id, path, f"cannot be read ({exc})") from exc
        missing = [k for k in wanted if k not in data]
        if missing:
            raise ClipError(clip_id, path, f"keys missing: {missing}")
        return data

    def read_video(self, clip_id: str) -> np.ndarray:
        """(49, 320, 432, 3) uint8 RGB frames of the clip."""
        return read_clip_video(self.clip_dir(clip_id) / keys.CLIP_VIDEO, clip_id,
                               (self.clip_frames,) + self.cache_hw)

    def load(self, clip_id: str, video: bool = True) -> ClipSample:
        meta = self.meta(clip_id)
        a = self.arrays(clip_id)
        known = {"id", "episode", "scene", "task", "instruction", "start_frame"}
        return ClipSample(
            clip_id=clip_id, episode=meta["episode"], scene=meta["scene"], task=meta["task"],
            instruction=meta["instruction"], start_frame=int(meta["start_frame"]),
            video=self.read_video(clip_id) if video else None,
            pressure=a[keys.CLIP_KEY_PRESSURE], onhand=a[keys.CLIP_KEY_ONHAND],
            joints=a[keys.CLIP_KEY_JOINTS], joints_valid=a[keys.CLIP_KEY_JOINTS_VALID],
            centroids=a[keys.CLIP_KEY_CENTROIDS], centroid_valid=a[keys.CLIP_KEY_CENTROID_VALID],
            regions=a[keys.CLIP_KEY_REGIONS], timestamps=a[keys.CLIP_KEY_TIMESTAMPS],
            extra={k: v for k, v in meta.items() if k not in known},
        )

    def split(self, name: str) -> list[str]:
        """Clip ids of split ``name`` (``<root>/splits/<name>.txt``), checked against the manifest."""
        from .splits import read_split

        ids = read_split(self.root, name)
        unknown = [c for c in ids if c not in self._clips]
        if unknown:
            raise ValueError(f"split {name!r} of {self.root} lists {len(unknown)} clips not in the "
                             f"manifest (first: {unknown[0]}); rerun `dtwm splits`")
        return ids


_ARRAY_KEYS = (keys.CLIP_KEY_PRESSURE, keys.CLIP_KEY_ONHAND, keys.CLIP_KEY_JOINTS,
               keys.CLIP_KEY_JOINTS_VALID, keys.CLIP_KEY_CENTROIDS, keys.CLIP_KEY_CENTROID_VALID,
               keys.CLIP_KEY_REGIONS, keys.CLIP_KEY_TIMESTAMPS)

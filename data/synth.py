"""Synthetic EgoTouch corpus in the real on-disk layout (``dtwm synth``).

Every file is written the way FORMAT.md describes the released corpus, so the reader, the clip
planner, the splits and the statistics run exactly the code path real data takes:

    <root>/split.json
    <root>/Home/metadata/...                     not a task folder (readers must skip it)
    <root>/<Scene>/<task>/<YYYYMMDD_HHMMSS_mmm>/  one episode, named by its start time (UTC)
        chest.mp4            640x480, 30 fps, MPEG-4 Part 2 ('mp4v', see below)
        left.mp4, right.mp4  64x48 wrist views, one frame per chest frame (content-free crops)
        jq_pressure.json     JSON Lines: ts, frame_index, sensor_left/right (256 raw bytes),
                             quat_left/right (w, x, y, z: our choice; the order is unconfirmed)
        pressure_grids.npz   the (T, 21, 21) grids derived from those raw bytes (below)
        wilor_hands.json     JSON Lines: left_pos/right_pos (21, 3) metres, head-camera frame,
                             or null / NaN-filled / all-zero when the hand was not detected
        hamer_hands.json     same layout, other noise; absent in the earliest quarter of episodes
        vive_poses.json      JSON Lines: poses.{chest,left_wrist,right_wrist}.{trans,rot}, ts,
                             frame_index (a plausible metric rig; unused by DTWM)
        manual_contact_annotation.json   one dict: per-hand contact flag and jittered contact
                             intervals (the corpus's own file is known to be unreliable)
        synth_events.json    not in the corpus: the world's ground-truth releases (slip /
                             place, frame, hand, course start; ``synth_events.episode_events``)

Omitted, because DTWM never reads them and they would dominate the cost: ``masks.npz``
(uint8 (T, N, 480, 640)), ``rokoko_hands.json`` (its layout is not documented), and the optional
``quality_issues.json`` / ``visualization.mp4`` / ``wilor_annotated.mp4``.

Grids: for every raw channel ``(raw[t] - raw[0])`` is divided by ``tactile_max`` (pressure
taxels) or ``bend_max`` (flexion channels) and clipped to [0, 1]; each on-hand cell shows its
channel through the corpus maps (``maps.cell_channel_grid``); the 224 off-hand cells are NaN.
The maxima are the episode's largest baseline-corrected values over both hands; every third
episode instead carries ``tactile_max_left/right`` and ``bend_max_left/right`` and is
normalised per hand (FORMAT.md's variant; ``tactile_max``/``bend_max`` are then the larger of the
two). :func:`grids_from_raw` is the single definition.

Video: opencv-python-headless ships no software H.264 encoder (its 'avc1' maps to the V4L2
hardware encoder, absent on servers), so the chest video is MPEG-4 Part 2 ('mp4v') in an .mp4
container; ``SynthConfig.codec`` selects another FourCC where the local OpenCV has one.

Deterministic: a seed gives the same corpus (.npz and .json files byte-identical, videos
decoding to identical frames), and a larger corpus with the same seed starts with the same
episodes (only which early ones lack HaMeR depends on the count). Each episode draws its event
model, tactile bytes, motion, detections and scene texture from separate streams of
``(seed, index)``, so ``video=False`` changes nothing else.
"""

from __future__ import annotations

import json
import math
import shutil
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from datetime import datetime, timedelta, timezone
from pathlib import Path
from typing import Iterable

import numpy as np

from . import keys, maps
from .channels import layout
from .config_base import ConfigBase, at_least, check_fields, within
from .skeleton import Pinhole
from .synth_events import (
    HOLD,
    WORLD_VERSION,
    ContactDynamics,
    HandEvents,
    simulate_events,
    tactile_raw,
    write_episode_events,
)
from .synth_world import (
    FrameRenderer,
    HandMotion,
    SceneObject,
    head_sway,
    make_objects,
    plan_motion,
    scene_background,
)
from .video_io import open_writer

SYNTH_INFO = "synth_info.json"  # provenance, inside Home/metadata/ (readers skip that folder)
TASKS = {
    "Home": ("pick_up_a_cup", "open_a_spray_can", "fold_clothes", "pour_water_into_a_bowl",
             "organize_medicine", "pick_up_toothpaste", "use_a_thermometer", "squeeze_a_duck_toy"),
    "Office": ("use_a_stapler", "pick_up_a_mug", "sort_documents", "drag_a_chair"),
    "Outdoor": ("pick_up_a_ball", "push_a_cart", "water_a_plant"),
    "Retail": ("scan_a_product", "grasp_sunscreen", "pick_up_earphones", "organize_a_shelf"),
    "Workbench": ("use_a_g_clamp", "rotate_a_table_clamp", "tighten_a_screw", "sort_tools"),
}
SCENE_WEIGHTS = {"Home": 0.5, "Retail": 0.15, "Workbench": 0.13, "Outdoor": 0.13, "Office": 0.09}
MISSING_FRACTION = {"left": 0.1065, "right": 0.1214}  # paper, appendix "Dataset and preprocessing"
PRESENT, MISSING_NULL, MISSING_NAN, MISSING_ZERO = 0, 1, 2, 3


@dataclass
class SynthConfig(ConfigBase):
    """What ``dtwm synth`` writes."""

    episodes: int = 20
    """Number of episode folders."""
    seed: int = 0
    """Everything is a function of this seed (and each episode's index)."""
    frames: tuple[int, int] = (150, 400)
    """Inclusive range of episode lengths, frames (each holds several 49-frame clips)."""
    video: bool = True
    """Write chest.mp4 and the wrist videos. False writes the tactile and joint streams only
    (fast, for statistics; such a corpus is not readable as an EgoTouch corpus)."""
    codec: str = "mp4v"
    """FourCC of the chest and wrist videos (see the module docstring about H.264)."""
    wrist_hw: tuple[int, int] = (48, 64)
    """Height and width of the content-free wrist videos."""
    hamer_missing_share: float = 0.25
    """The earliest this share of episodes lacks hamer_hands.json, as in the corpus."""
    workers: int = 1
    """Episodes written in parallel processes (1 = in this process)."""
    dynamics: ContactDynamics = field(default_factory=ContactDynamics)
    """Grasp, force and release process (the planted contact effect)."""

    def __post_init__(self):
        self.frames, self.wrist_hw = tuple(self.frames), tuple(self.wrist_hw)
        (lo, hi), (h, w) = self.frames, self.wrist_hw
        rules = {
            **at_least(self, 1, "episodes", "workers"),
            "frames": (keys.CLIP_FRAMES <= lo <= hi, f"must be {keys.CLIP_FRAMES} <= lo <= hi"),
            "codec": (len(self.codec) == 4, "must be a 4-character FourCC"),
            **within(self, 0, 1, "hamer_missing_share"),
            "wrist_hw": (h >= 8 and w >= 8 and not h % 2 and not w % 2, "must be even and >= 8"),
        }
        check_fields(self, rules)


@dataclass(frozen=True)
class EpisodePlan:
    """Where and when one episode was 'recorded'."""

    index: int
    scene: str
    task: str
    start: datetime
    """Start time (UTC); the folder name."""
    num_frames: int
    session: int
    """Recording session (same scene and task, back-to-back starts)."""
    hamer: bool
    """Whether hamer_hands.json is written."""
    per_hand_maxima: bool
    """Whether the grids are normalised per hand (and carry the per-hand maxima)."""

    @property
    def folder(self) -> str:
        ms = self.start.microsecond // 1000
        return f"{self.start.strftime(keys.EPISODE_TIME_FORMAT)}_{ms:03d}"

    @property
    def relpath(self) -> Path:
        return Path(self.scene) / self.task / self.folder


# ------------------------------------------------------------------------------ plan
def _session_sizes(rng: np.random.Generator, n: int) -> list[int]:
    # The first three sessions are fixed so even a tiny corpus has a back-to-back session, a
    # session in another scene, and the first session's task again on another day.
    sizes = [3, 1, 2]
    while sum(sizes) < n:
        sizes.append(int(rng.choice([1, 2, 3, 4], p=[0.3, 0.3, 0.25, 0.15])))
    out, left = [], n
    for s in sizes:
        if left <= 0:
            break
        out.append(min(s, left))
        left -= s
    return out


def plan_corpus(config: SynthConfig) -> list[EpisodePlan]:
    """Scenes, tasks, sessions and start times of every episode (chronological order)."""
    rng = np.random.default_rng([config.seed, 0x5E55])
    scenes = list(SCENE_WEIGHTS)
    weights = np.array([SCENE_WEIGHTS[s] for s in scenes])
    clock = datetime(2025, 3, 3, 9, 0, tzinfo=timezone.utc)
    clock += timedelta(days=int(rng.integers(0, 60)))
    plans: list[EpisodePlan] = []
    history: list[tuple[str, str]] = []
    n_hamerless = math.ceil(config.hamer_missing_share * config.episodes)
    # Sizes come from their own stream, so a larger corpus starts with the same sessions.
    sizes = _session_sizes(np.random.default_rng([config.seed, 0x5122]), config.episodes)
    # Every other session early on visits a scene not seen yet, so 20 episodes cover all five.
    unseen = [str(s) for s in rng.permutation([s for s in scenes if s != "Home"])]
    for k, size in enumerate(sizes):
        if k == 0:
            scene = "Home"
        elif k % 2 == 1 and unseen:
            scene = unseen.pop(0)
        else:
            scene = str(rng.choice(scenes, p=weights / weights.sum()))
        fresh = [t for t in TASKS[scene] if (scene, t) not in history] or list(TASKS[scene])
        task = str(rng.choice(fresh))
        if k == 2:  # the first session's task again, on another day
            scene, task = history[0]
        elif k > 2 and rng.random() < 0.2:  # now and then, a known task in a later session
            scene, task = history[int(rng.integers(len(history)))]
        history.append((scene, task))
        # Sessions are hours to days apart; episodes in one are back to back (< 300 s apart).
        clock += timedelta(hours=float(rng.uniform(2.0, 30.0)))
        start = clock.replace(microsecond=int(rng.integers(0, 1000)) * 1000)
        for _ in range(size):
            i = len(plans)
            n = int(rng.integers(config.frames[0], config.frames[1] + 1))
            plans.append(EpisodePlan(i, scene, task, start, n, k, hamer=i >= n_hamerless,
                                     per_hand_maxima=i % 3 == 2))
            gap = n / keys.FPS + float(rng.uniform(10.0, 60.0))
            start = start + timedelta(seconds=gap)
            start = start.replace(microsecond=int(rng.integers(0, 1000)) * 1000)
        clock = start
    return plans


# ----------------------------------------------------------------------------- grids
@dataclass(frozen=True)
class Maxima:
    """Per-episode normalisation maxima (raw-byte units above the first-frame baseline)."""

    tactile: dict[str, float]
    """hand -> divisor of the pressure taxels."""
    bend: dict[str, float]
    """hand -> divisor of the flexion channels."""
    per_hand: bool
    """Whether the two hands were normalised separately."""


def _flexion_raw(hand: str) -> np.ndarray:
    lay = layout(hand)
    return lay.raw_index[lay.flexion]


def _onhand_raw(hand: str, flexion: bool) -> np.ndarray:
    lay = layout(hand)
    return lay.raw_index[lay.flexion if flexion else ~lay.flexion]


def episode_maxima(raw: dict[str, np.ndarray], per_hand: bool) -> Maxima:
    """The largest baseline-corrected value of the pressure and flexion channels (>= 1)."""
    tac, bend = {}, {}
    for hand in keys.HANDS:
        corr = raw[hand].astype(np.float64) - raw[hand][0]
        tac[hand] = max(1.0, float(corr[:, _onhand_raw(hand, False)].max()))
        bend[hand] = max(1.0, float(corr[:, _onhand_raw(hand, True)].max()))
    if not per_hand:
        t, b = max(tac.values()), max(bend.values())
        tac, bend = {h: t for h in keys.HANDS}, {h: b for h in keys.HANDS}
    return Maxima(tac, bend, per_hand)


def grids_from_raw(raw: np.ndarray, hand: str, tactile_max: float, bend_max: float) -> np.ndarray:
    """(T, 256) raw glove bytes -> (T, 21, 21) float32 grid as the corpus stores it.

    ``clip((raw - raw[0]) / max, 0, 1)`` with ``bend_max`` for the flexion channels and
    ``tactile_max`` for the rest, shown at every cell of the channel (corpus map), NaN off-hand.
    """
    raw = np.asarray(raw)
    if raw.ndim != 2 or raw.shape[1] != keys.RAW_CHANNELS:
        raise ValueError(f"raw must be (T, {keys.RAW_CHANNELS}), got {raw.shape}")
    corr = raw.astype(np.float64) - raw[0].astype(np.float64)  # (T, 256)
    scale = np.full(keys.RAW_CHANNELS, float(tactile_max))
    scale[_flexion_raw(hand)] = float(bend_max)
    norm = np.clip(corr / scale, 0.0, 1.0).astype(np.float32)
    cell = maps.cell_channel_grid(hand)  # (21, 21), -1 off-hand
    grid = np.full((raw.shape[0], keys.GRID_SIZE, keys.GRID_SIZE), np.nan, np.float32)
    on = cell >= 0
    grid[:, on] = norm[:, cell[on]]
    return grid


# ------------------------------------------------------------------------- detections
def missing_detections(rng: np.random.Generator, T: int, fraction: float) -> np.ndarray:
    """(T,) int8 PRESENT or the form a missing detection takes, in runs of varying length.

    Exactly ``round(fraction * T)`` frames are missing; half the time one run is longer than
    the 30-frame gap the reader fills, so some gaps stay undrawn.
    """
    M = int(round(fraction * T))
    runs: list[int] = []
    if M > 31 and rng.random() < 0.5:
        runs.append(int(rng.integers(31, min(M, 60) + 1)))
    while sum(runs) < M:
        runs.append(int(min(rng.geometric(0.25), M - sum(runs))))
    runs = [runs[i] for i in rng.permutation(len(runs))]
    free = T - M - (len(runs) - 1)  # frames left for the gaps (>= 1 between runs)
    out = np.zeros(T, np.int8)
    if not runs or free < 0:
        return out
    offsets = np.sort(rng.integers(0, free + 1, len(runs)))
    start = 0
    for k, (off, n) in enumerate(zip(offsets, runs)):
        s = int(off) + start + k
        out[s:s + n] = rng.choice([MISSING_NULL, MISSING_NAN, MISSING_ZERO], p=[0.45, 0.45, 0.1])
        start += n
    return out


# ---------------------------------------------------------------------------- writers
def _write_jsonl(path: Path, rows: Iterable[dict]) -> None:
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))


def _joint_value(joints: np.ndarray, code: int):
    """One hand of one wilor/hamer row: a (21, 3) list, or the missing form ``code`` names."""
    if code == MISSING_NULL:
        return None
    if code == MISSING_NAN:
        return [[math.nan] * 3 for _ in range(keys.NUM_JOINTS)]
    if code == MISSING_ZERO:
        return [[0.0] * 3 for _ in range(keys.NUM_JOINTS)]
    return np.round(joints, 5).tolist()


def write_hand_joints(path: Path, joints: np.ndarray, missing: np.ndarray) -> None:
    """JSON Lines of ``left_pos``/``right_pos`` from joints (T, 2, 21, 3) and missing (T, 2)."""
    _write_jsonl(path, (
        {keys.KEY_JOINTS[h]: _joint_value(joints[t, i], int(missing[t, i]))
         for i, h in enumerate(keys.HANDS)}
        for t in range(joints.shape[0])
    ))


def _quaternion(angle: np.ndarray, side: float) -> np.ndarray:
    """(T, 4) (w, x, y, z): a glove pitched 20 degrees, rolled by the hand's in-plane tilt."""
    half = 0.5 * side * angle
    pitch = math.radians(10.0)  # half of 20 degrees
    w = np.cos(half) * math.cos(pitch)
    x = np.cos(half) * math.sin(pitch)
    y = np.sin(half) * math.sin(pitch)
    z = np.sin(half) * math.cos(pitch)
    return np.stack([w, x, y, z], -1)


def write_jq_pressure(path: Path, ts: np.ndarray, raw: dict[str, np.ndarray],
                      quat: dict[str, np.ndarray]) -> None:
    _write_jsonl(path, (
        {keys.KEY_TS: float(ts[t]), keys.KEY_FRAME_INDEX: t,
         **{keys.KEY_SENSOR[h]: raw[h][t].tolist() for h in keys.HANDS},
         **{keys.KEY_QUAT[h]: np.round(quat[h][t], 6).tolist() for h in keys.HANDS}}
        for t in range(ts.shape[0])
    ))


def write_pressure_grids(path: Path, grids: dict[str, np.ndarray], maxima: Maxima) -> None:
    arrays = {}
    for h in keys.HANDS:
        arrays[keys.KEY_GRID[h]] = grids[h]
        arrays[keys.KEY_BASELINE[h]] = np.bool_(True)
    T = grids["left"].shape[0]
    arrays[keys.KEY_GRID_SIZE] = np.int64(keys.GRID_SIZE)
    arrays[keys.KEY_NUM_FRAMES] = np.int64(T)
    arrays[keys.KEY_TACTILE_MAX] = np.float64(max(maxima.tactile.values()))
    arrays[keys.KEY_BEND_MAX] = np.float64(max(maxima.bend.values()))
    arrays[keys.KEY_SEPARATE_NORMALIZATION] = np.bool_(True)
    if maxima.per_hand:
        for h in keys.HANDS:
            arrays[f"{keys.KEY_TACTILE_MAX}_{h}"] = np.float64(maxima.tactile[h])
            arrays[f"{keys.KEY_BEND_MAX}_{h}"] = np.float64(maxima.bend[h])
    np.savez_compressed(path, **arrays)


def write_vive_poses(path: Path, ts: np.ndarray, wrist: dict[str, np.ndarray],
                     quat: dict[str, np.ndarray], sway: np.ndarray) -> None:
    """A plausible metric rig: chest 1.45 m up, wrists ~0.45 m in front (y up, metres)."""
    T = ts.shape[0]
    chest = np.stack([0.002 * sway[:, 0], 1.45 - 0.002 * sway[:, 1], np.zeros(T)], -1)
    rows = []
    for t in range(T):
        poses = {"chest": {"trans": np.round(chest[t], 5).tolist(), "rot": [1.0, 0.0, 0.0, 0.0]}}
        for h in keys.HANDS:
            p = wrist[h][t] * (0.45 / wrist[h][t, 2])  # the camera-frame ray, at arm's length
            trans = chest[t] + np.array([p[0], -p[1], p[2]])
            poses[f"{h}_wrist"] = {"trans": np.round(trans, 5).tolist(),
                                   "rot": np.round(quat[h][t], 6).tolist()}
        rows.append({"poses": poses, keys.KEY_TS: float(ts[t]), keys.KEY_FRAME_INDEX: t})
    _write_jsonl(path, rows)


def write_manual_contact(path: Path, events: dict[str, HandEvents], rng) -> None:
    """One dict of per-hand contact flags and hand-annotated (jittered) contact intervals."""
    doc = {"annotator": "synthetic"}
    intervals = {}
    for h in keys.HANDS:
        hold = np.concatenate([[False], events[h].phase == HOLD, [False]])
        edges = np.flatnonzero(np.diff(hold.astype(np.int8)))
        spans = [[max(0, int(a + rng.integers(-4, 5))), int(b + rng.integers(-4, 5))]
                 for a, b in zip(edges[::2], edges[1::2])]
        doc[f"{h}_hand_contact"] = bool(spans)
        intervals[h] = spans
    doc["contact_intervals"] = intervals
    path.write_text(json.dumps(doc, indent=1))


def write_videos(folder: Path, renderer: FrameRenderer, T: int, config: SynthConfig) -> None:
    """chest.mp4 at 640x480 and the two small wrist videos, frame by frame."""
    chest = open_writer(folder / keys.CHEST_VIDEO, (keys.CAMERA_H, keys.CAMERA_W), keys.FPS, config.codec)
    wrists = {h: open_writer(folder / name, config.wrist_hw, keys.FPS, config.codec)
              for h, name in (("left", keys.LEFT_WRIST_VIDEO), ("right", keys.RIGHT_WRIST_VIDEO))}
    buf = np.empty((keys.CAMERA_H, keys.CAMERA_W, 3), np.uint8)
    try:
        for t in range(T):
            img = renderer.frame(t, out=buf)
            chest.write(img)
            for h, w in wrists.items():
                w.write(renderer.wrist_view(img, t, h, config.wrist_hw))
    finally:
        chest.release()
        for w in wrists.values():
            w.release()


# ---------------------------------------------------------------------------- episodes
@dataclass
class EpisodeContent:
    """Everything one synthetic episode holds, before it is written."""

    plan: EpisodePlan
    ts: np.ndarray
    """(T,) float64 epoch seconds."""
    events: dict[str, HandEvents]
    """hand -> grasp/force/closure timeline (the event model)."""
    raw: dict[str, np.ndarray]
    """hand -> (T, 256) int16 raw glove bytes."""
    maxima: Maxima
    grids: dict[str, np.ndarray]
    """hand -> (T, 21, 21) float32, NaN off-hand."""
    joints: np.ndarray
    """(T, 2, 21, 3) noise-free joints (what the glove drawing uses)."""
    wilor: np.ndarray
    """(T, 2, 21, 3) the detector's joints (noise added); see ``missing``."""
    missing: np.ndarray
    """(T, 2) int8 PRESENT or the missing form of each WiLoR detection."""
    hamer: np.ndarray
    """(T, 2, 21, 3) HaMeR-style joints (other noise)."""
    hamer_missing: np.ndarray
    """(T, 2) int8, like ``missing``."""
    quat: dict[str, np.ndarray]
    """hand -> (T, 4) glove orientation (w, x, y, z)."""
    motions: dict[str, HandMotion]
    objects: list[SceneObject]
    sway: np.ndarray
    """(T, 2) int head-sway pixel offset of the scene."""
    background_rng: np.random.Generator
    """Draws the scene texture when the video is rendered (its own stream)."""
    misc_rng: np.random.Generator

    def renderer(self) -> FrameRenderer:
        """The chest-camera renderer of this episode (draws the scene texture on first use)."""
        bg = scene_background(self.background_rng, self.plan.scene)
        return FrameRenderer(bg, self.objects, self.sway, self.motions, Pinhole.wilor_default())


def simulate_episode(plan: EpisodePlan, config: SynthConfig) -> EpisodeContent:
    """Draw one episode from (seed, plan.index): events, tactile, motion, detections."""
    streams = np.random.SeedSequence([config.seed, 0xE915, plan.index]).spawn(6)
    r_ev, r_tac, r_world, r_det, r_misc, r_bg = (np.random.default_rng(s) for s in streams)
    T = plan.num_frames
    events = {h: simulate_events(r_ev, T, config.dynamics) for h in keys.HANDS}
    raw = {h: tactile_raw(events[h], h, r_tac) for h in keys.HANDS}
    maxima = episode_maxima(raw, plan.per_hand_maxima)
    grids = {h: grids_from_raw(raw[h], h, maxima.tactile[h], maxima.bend[h]) for h in keys.HANDS}
    cam = Pinhole.wilor_default()
    objects = make_objects(r_world, T)
    sway = head_sway(r_world, T)
    motions = {h: plan_motion(r_world, events[h], h, cam, float(r_world.uniform(15.5, 19.0)),
                              objects, sway) for h in keys.HANDS}
    joints = np.stack([motions[h].joints for h in keys.HANDS], 1)  # (T, 2, 21, 3)
    share = {h: MISSING_FRACTION[h] + r_det.uniform(-0.02, 0.02) for h in keys.HANDS}
    missing = np.stack([missing_detections(r_det, T, share[h]) for h in keys.HANDS], 1)  # (T, 2)
    depth_noise = np.array([1.0, 1.0, 10.0])  # monocular depth is the least certain axis
    wilor = joints + r_det.normal(0.0, 0.0015, joints.shape) * depth_noise
    hamer_missing = np.stack([missing_detections(r_det, T, 0.14) for _ in keys.HANDS], 1)
    hamer = joints + r_det.normal(0.0, 0.0025, joints.shape) * depth_noise
    t0 = plan.start.timestamp() + float(r_misc.uniform(0.05, 0.4))
    ts = np.round(t0 + np.arange(T) / keys.FPS, 6)
    quat = {h: _quaternion(motions[h].angle, 1.0 if h == "left" else -1.0) for h in keys.HANDS}
    return EpisodeContent(plan, ts, events, raw, maxima, grids, joints, wilor, missing, hamer,
                          hamer_missing, quat, motions, objects, sway, r_bg, r_misc)


def write_episode(content: EpisodeContent, root: Path, config: SynthConfig) -> Path:
    """Write one episode folder under ``root``; returns it."""
    folder = Path(root) / content.plan.relpath
    folder.mkdir(parents=True, exist_ok=True)
    write_jq_pressure(folder / keys.JQ_PRESSURE, content.ts, content.raw, content.quat)
    write_pressure_grids(folder / keys.PRESSURE_GRIDS, content.grids, content.maxima)
    write_hand_joints(folder / keys.WILOR_HANDS, content.wilor, content.missing)
    if content.plan.hamer:
        write_hand_joints(folder / keys.HAMER_HANDS, content.hamer, content.hamer_missing)
    wrists = {h: content.motions[h].wrist for h in keys.HANDS}
    write_vive_poses(folder / keys.VIVE_POSES, content.ts, wrists, content.quat, content.sway)
    write_manual_contact(folder / MANUAL_CONTACT, content.events, content.misc_rng)
    write_episode_events(folder, content.events)
    if config.video:
        write_videos(folder, content.renderer(), content.plan.num_frames, config)
    return folder


MANUAL_CONTACT = "manual_contact_annotation.json"


def _synthesize_one(args: tuple[EpisodePlan, str, SynthConfig]) -> str:
    plan, root, config = args
    try:
        return str(write_episode(simulate_episode(plan, config), Path(root), config))
    except Exception as exc:  # name the episode; the corpus is unusable without it
        raise RuntimeError(f"synthetic episode {plan.relpath}: {exc}") from exc


# ------------------------------------------------------------------------------ corpus
def _prepare_root(root: Path, overwrite: bool) -> None:
    if root.exists() and any(root.iterdir()):
        ours = (root / "Home" / keys.NON_TASK_DIRS[0] / SYNTH_INFO).is_file()
        if not overwrite:
            raise FileExistsError(f"{root} is not empty; choose an empty folder or pass overwrite")
        if not ours:
            raise FileExistsError(
                f"{root} is not empty and is not a synthetic corpus; not deleting it")
        shutil.rmtree(root)
    root.mkdir(parents=True, exist_ok=True)


def _write_corpus_files(root: Path, plans: list[EpisodePlan], config: SynthConfig) -> None:
    """split.json (the released split file's shape) and the Home/metadata folder."""
    pairs = sorted({(p.scene, p.task) for p in plans})
    rng = np.random.default_rng([config.seed, 0x5B11])
    names = ("train", "val", "test_seen", "test_unseen")
    which = rng.choice(len(names), len(pairs), p=[0.6, 0.15, 0.15, 0.1])
    split = {n: [f"hdf5/{s}/{t}/traj.hdf5" for (s, t), w in zip(pairs, which) if w == i]
             for i, n in enumerate(names)}
    (root / keys.SPLIT_FILE).write_text(json.dumps(split, indent=1))
    meta = root / "Home" / keys.NON_TASK_DIRS[0]
    (meta / "sessions").mkdir(parents=True, exist_ok=True)
    (meta / "tasks.json").write_text(json.dumps({s: list(TASKS[s]) for s in TASKS}, indent=1))
    sessions = {}
    for p in plans:
        sessions.setdefault(str(p.session), []).append(str(p.relpath))
    (meta / "sessions" / "sessions.json").write_text(json.dumps(sessions, indent=1))
    info = {k: v for k, v in config.to_dict().items() if k not in ("workers",)}
    info["generator"] = "dtwm_data.synth"
    info["world_version"] = WORLD_VERSION
    (meta / SYNTH_INFO).write_text(json.dumps(info, indent=1, default=str))


def written_frames(episode: str | Path) -> int:
    """Frames of an episode folder :func:`synthesize_corpus` wrote: the rows of its glove
    stream (one JSON line per frame, with or without video)."""
    with open(Path(episode) / keys.JQ_PRESSURE, "rb") as fh:
        return sum(1 for _ in fh)


def synthesize_corpus(out: str | Path, episodes: int | None = None, seed: int | None = None, *,
                      config: SynthConfig | None = None, progress: bool = False,
                      overwrite: bool = False) -> list[Path]:
    """Write a synthetic corpus to ``out``; returns the episode folders (chronological).

    ``episodes`` and ``seed`` override those of ``config``. ``out`` must be empty or missing;
    with ``overwrite`` a previous synthetic corpus there is replaced (nothing else is deleted).
    """
    from dataclasses import replace

    from tqdm import tqdm

    config = config or SynthConfig()
    if episodes is not None or seed is not None:
        config = replace(config, episodes=config.episodes if episodes is None else int(episodes),
                         seed=config.seed if seed is None else int(seed))
    root = Path(out)
    _prepare_root(root, overwrite)
    plans = plan_corpus(config)
    _write_corpus_files(root, plans, config)
    jobs = [(p, str(root), config) for p in plans]
    bar = tqdm(total=len(jobs), desc="synth", unit="episode", disable=not progress)
    try:
        if config.workers == 1:
            for job in jobs:
                _synthesize_one(job)
                bar.update()
        else:
            import multiprocessing as mp

            with ProcessPoolExecutor(config.workers, mp_context=mp.get_context("spawn")) as pool:
                for _ in pool.map(_synthesize_one, jobs):
                    bar.update()
    finally:
        bar.close()
    return [root / p.relpath for p in plans]

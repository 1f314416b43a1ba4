"""Sliding-window training data: a window at any start frame of an episode, from a latent cache.

The clip cache cuts episodes into non-overlapping 49-frame clips from frame 0, so the clip path
trains the transformer on windows starting at 0, 49, 98, ... only (about 1/49 of the windows an
episode holds; model audit 2026-12-23, section 5). Here the clips of one episode are joined back
into the episode (they are contiguous: ``dtwm_data.clips.plan_clips``), encoded once, and every
window ``frames`` long starting at a multiple of ``WindowConfig.stride`` is composed from the
cache without running the codec.

Why composing is exact: the codec must be *groupwise* (``VideoCodec.groupwise``, the PCA block
codec): latent 0 of a window is its first frame through the first-frame basis, latent j > 0 its
frames 4j-3 .. 4j through the group basis, and no latent sees another group's pixels. A window
starting at s therefore needs the first-frame latent of frame s and the group latents of the
groups starting at s + 1, s + 5, ...: those depend on the *phase* s mod 4 only. Per episode and
phase p the cache holds (``PhaseLatents``) the episode encoded as one long clip from frame p (its
group latents), the first-frame latent of every frame p + 4i, and (anchored models) the latent
of a group holding frame p + 4i; the same three for the skeleton render. ``stride`` 1 caches all
4 phases (any start frame), 2 caches phases 0 and 2, 4 caches phase 0 only (a quarter of the
memory: ~60 KB per episode frame at the tiny preset's 64 x 12 x 16 latents, against ~240 KB at
stride 1). Per-frame readings and render centroids are cached for the whole episode and cut /
latent-reduced per window.

A window comes out as a ``ClipEncoding`` (``dtwm_model.network.inputs``), so ``InputBuilder.training_inputs``
and its reference construction (``InputBuilder.composed_reference``) serve clips and windows alike.
Draws are uniform over all windows of the training episodes (so longer episodes give more), K
from ``TrainConfig.k_choices`` as on the clip path. The split stays by episode: only the clips of
the training split are joined, and a gap in an episode's clips (a clip left out) starts a new
segment, so no window spans frames the split did not give.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Callable

import numpy as np
import torch

from dtwm_data import keys
from dtwm_data.skeleton import hand_centroids, latent_reduce
from dtwm_model.network.inputs import ClipEncoding, InputBuilder, frames_to_tensor

__all__ = ["WindowConfig", "PhaseLatents", "EpisodeLatents", "LatentWindows", "episode_segments",
           "encode_episode", "compose_window"]

log = logging.getLogger(__name__)


@dataclass
class WindowConfig:
    """Which windows the sliding-window path draws, and how the cache is built."""

    stride: int = 1
    """Start-frame stride: 1 (any start frame, 4 phases cached), 2 or 4 (one phase, a quarter of
    the memory). Must divide the codec's temporal group (4)."""
    frames: int = keys.CLIP_FRAMES
    """Frames per window: the clip length the model is built for (49)."""
    hold_chunk: int = 64
    """Held frames encoded per codec call while building the hold latents (bounds memory)."""
    max_gib: float = 8.0
    """Refuse to build a cache estimated above this many GiB (say so, suggest a larger stride)."""

    def __post_init__(self):
        if self.stride not in (1, 2, 4):
            raise ValueError(f"WindowConfig.stride: {self.stride} must be 1, 2 or 4 (a divisor of the "
                             f"codec's temporal group {keys.TEMPORAL_GROUP})")
        if self.frames < 1 or (self.frames - 1) % keys.TEMPORAL_GROUP:
            raise ValueError(f"WindowConfig.frames: {self.frames} must be 1 + {keys.TEMPORAL_GROUP}k")
        if self.hold_chunk < 1:
            raise ValueError(f"WindowConfig.hold_chunk: {self.hold_chunk} must be >= 1")
        if self.max_gib <= 0:
            raise ValueError(f"WindowConfig.max_gib: {self.max_gib} must be positive")

    @property
    def phases(self) -> list[int]:
        return list(range(0, keys.TEMPORAL_GROUP, self.stride))


@dataclass
class PhaseLatents:
    """One phase p of an episode (video or skeleton): everything windows starting at p + 4i need."""

    first: torch.Tensor
    """(n, z, h, w) first-frame latent of frame p + 4i, i = 0..n-1."""
    groups: torch.Tensor
    """(n - 1, z, h, w) group latent of frames p + 4i + 1 .. p + 4i + 4."""
    holds: torch.Tensor | None = None
    """(n, z, h, w) latent of a group holding frame p + 4i (anchored builders; video only)."""

    def nbytes(self) -> int:
        return sum(t.numel() * t.element_size() for t in (self.first, self.groups, self.holds) if t is not None)


@dataclass
class EpisodeLatents:
    """The cache of one episode segment (contiguous clips of one episode)."""

    episode: str
    prompt: str
    num_frames: int
    video: dict[int, PhaseLatents]
    skeleton: dict[int, PhaseLatents]
    readings: tuple[torch.Tensor, torch.Tensor]
    """Per hand (F, N_h) standardised readings of every frame."""
    centroids: np.ndarray
    """(F, 2, 2) render centroids (y, x) per frame."""
    centroid_valid: np.ndarray
    """(F, 2) bool."""

    def nbytes(self) -> int:
        return sum(p.nbytes() for d in (self.video, self.skeleton) for p in d.values())


# ----------------------------------------------------------------------------- segments
def _place(store, clip_id: str) -> tuple[str, int]:
    meta = getattr(store, "meta", None)
    if meta is not None:
        m = meta(clip_id)
        return str(m["episode"]), int(m["start_frame"])
    s = store.load(clip_id, video=False)
    return s.episode, int(s.start_frame)


def episode_segments(store, clip_ids: list[str], clip_frames: int = keys.CLIP_FRAMES
                     ) -> list[tuple[str, list[str]]]:
    """(episode, clip ids in frame order) for every run of contiguous clips of one episode; a
    missing clip (not in ``clip_ids``) ends a run."""
    by_episode: dict[str, list[tuple[int, str]]] = {}
    for c in clip_ids:
        ep, start = _place(store, c)
        by_episode.setdefault(ep, []).append((start, c))
    segments = []
    for ep in sorted(by_episode):
        run, last = [], None
        for start, c in sorted(by_episode[ep]):
            if last is not None and start != last + clip_frames:
                segments.append((ep, run))
                run = []
            run.append(c)
            last = start
        segments.append((ep, run))
    return segments


# ----------------------------------------------------------------------------- encoding
def _phase_latents(builder: InputBuilder, video: torch.Tensor, p: int, holds: bool, chunk: int
                   ) -> PhaseLatents:
    """Encode phase ``p`` of a (3, F, H, W) episode video through the builder's codec."""
    g = builder.codec.temporal_factor
    k = (video.shape[1] - 1 - p) // g  # whole groups after frame p
    long_clip = builder._encode(video[:, p: p + 1 + g * k])  # (z, 1 + k, h, w)
    starts = video[:, p: p + 1 + g * k: g].permute(1, 0, 2, 3)  # (k + 1, 3, H, W)
    first = torch.cat([_encode_batch(builder, starts[i: i + chunk, :, None])[:, :, 0]
                       for i in range(0, starts.shape[0], chunk)])
    held = None
    if holds:
        held = torch.cat([_encode_batch(builder, starts[i: i + chunk, :, None].expand(-1, -1, 1 + g, -1, -1))
                          [:, :, 1] for i in range(0, starts.shape[0], chunk)])
    return PhaseLatents(first=first, groups=long_clip[:, 1:].permute(1, 0, 2, 3).contiguous(), holds=held)


def _encode_batch(builder: InputBuilder, videos: torch.Tensor) -> torch.Tensor:
    dev = next(iter(builder.codec.buffers()), torch.empty(0)).device
    return builder.codec.encode(videos.to(dev)).cpu()


def encode_episode(builder: InputBuilder, samples: list, config: WindowConfig) -> EpisodeLatents:
    """Contiguous ClipSamples of one episode -> its cache (``EpisodeLatents``)."""
    if not builder.composable:
        raise ValueError("sliding windows need a groupwise codec and a pathway that does not redraw "
                         "the skeleton per K (InputBuilder.composable); use the clip path")
    first = samples[0]
    for s in samples:
        if s.video is None:
            raise ValueError(f"clip {s.clip_id}: loaded without video")
    video = torch.cat([frames_to_tensor(s.video, builder.hw) for s in samples], dim=1)
    joints = np.concatenate([s.joints for s in samples])
    valid = np.concatenate([s.joints_valid for s in samples])
    pressure = np.concatenate([np.asarray(s.pressure, dtype=np.float32) for s in samples])
    render = builder.render(joints, valid)
    cen, ok = hand_centroids(render)
    pressure = builder._edit_pressure(pressure, first.onhand)
    skeleton = frames_to_tensor(render, builder.hw)
    video_ph = {p: _phase_latents(builder, video, p, builder.anchored, config.hold_chunk) for p in config.phases}
    skel_ph = {p: _phase_latents(builder, skeleton, p, False, config.hold_chunk) for p in config.phases}
    return EpisodeLatents(
        episode=first.episode, prompt=first.instruction or keys.instruction_for_task(first.task),
        num_frames=int(video.shape[1]), video=video_ph, skeleton=skel_ph, readings=builder.readings(pressure),
        centroids=cen, centroid_valid=ok)


def _window_latents(ph: PhaseLatents, i: int, n: int) -> torch.Tensor:
    """(z, n, h, w): first-frame latent i, then groups i .. i + n - 2."""
    return torch.cat([ph.first[i: i + 1], ph.groups[i: i + n - 1]]).permute(1, 0, 2, 3)


def compose_window(ep: EpisodeLatents, start: int, frames: int = keys.CLIP_FRAMES,
                   group: int = keys.TEMPORAL_GROUP) -> ClipEncoding:
    """The ``ClipEncoding`` of the window ``start .. start + frames - 1`` of a cached episode
    (equal, to float rounding, to ``InputBuilder.encode_clip`` of those frames)."""
    if not 0 <= start <= ep.num_frames - frames:
        raise ValueError(f"episode {ep.episode}: window start {start} outside 0..{ep.num_frames - frames}")
    p, i = start % group, start // group
    if p not in ep.video:
        raise ValueError(f"episode {ep.episode}: start {start} is in phase {p}, not cached "
                         f"(phases {sorted(ep.video)})")
    n = 1 + (frames - 1) // group
    vid, skel = ep.video[p], ep.skeleton[p]
    cen, ok = latent_reduce(ep.centroids[start: start + frames],
                            ep.centroid_valid[start: start + frames].astype(np.float32))
    return ClipEncoding(
        latents=_window_latents(vid, i, n), skeleton=_window_latents(skel, i, n),
        readings=tuple(r[start: start + frames] for r in ep.readings),
        centroids=torch.from_numpy(cen).float(), valid=torch.from_numpy(ok), prompt=ep.prompt,
        holds=None if vid.holds is None else vid.holds[i: i + n])


# ------------------------------------------------------------------------------ dataset
class LatentWindows:
    """Every window of the training episodes, drawn uniformly, composed from the cache.

    ``store`` needs ``load(clip_id)`` (-> ClipSample) and, to place clips without reading them,
    ``meta(clip_id)`` (``dtwm_data.clips.ClipStore``). Episodes are encoded on first use or by
    ``build``; everything lives in memory (``nbytes``)."""

    def __init__(self, builder: InputBuilder, store, clip_ids: list[str], config: WindowConfig | None = None,
                 segments: list[tuple[str, list[str]]] | None = None):
        self.builder, self.store, self.config = builder, store, config or WindowConfig()
        if not builder.composable:
            raise ValueError("sliding windows need a groupwise codec (the PCA codec) and no per-K "
                             "skeleton redraw (InputBuilder.composable); train on clips instead")
        if self.config.frames != builder.num_frames:
            raise ValueError(f"WindowConfig.frames {self.config.frames} != the builder's {builder.num_frames}")
        clip_frames = getattr(store, "clip_frames", keys.CLIP_FRAMES)
        self.segments = segments if segments is not None else episode_segments(store, clip_ids, clip_frames)
        self.clip_frames = clip_frames
        counts = [len(range(0, len(c) * clip_frames - self.config.frames + 1, self.config.stride))
                  for _, c in self.segments]
        if not sum(counts):
            raise ValueError(f"no window of {self.config.frames} frames in {len(self.segments)} episode segments")
        self.counts = np.asarray(counts, dtype=np.int64)
        self.cumulative = np.cumsum(self.counts)
        self._cache: dict[int, EpisodeLatents] = {}

    def __len__(self) -> int:
        return int(self.cumulative[-1])

    @property
    def num_frames(self) -> int:
        return sum(len(c) for _, c in self.segments) * self.clip_frames

    def estimated_bytes(self) -> int:
        """Cache size: per frame and cached phase, first + group (+ hold) latents of the video and
        first + group latents of the skeleton (each ~1/4 per phase)."""
        z, h, w = self.builder.codec.z_dim, *self.builder.latent_hw
        per_latent = z * h * w * 4
        streams = 4 + (1 if self.builder.anchored else 0)
        return int(self.num_frames / keys.TEMPORAL_GROUP * len(self.config.phases) * streams * per_latent)

    def share(self, index: int, count: int) -> "LatentWindows":
        """The segments process ``index`` of ``count`` draws from (every count-th; all of them,
        with a warning, when there are fewer segments than processes)."""
        if count <= 1:
            return self
        segs = self.segments[index::count] if len(self.segments) >= count else self.segments
        if len(self.segments) < count:
            log.warning("%d episode segments for %d processes: every process draws from all of them",
                        len(self.segments), count)
        return LatentWindows(self.builder, self.store, [], self.config, segments=segs)

    def episode(self, index: int) -> EpisodeLatents:
        if index not in self._cache:
            _, clips = self.segments[index]
            self._cache[index] = encode_episode(self.builder, [self.store.load(c) for c in clips], self.config)
        return self._cache[index]

    def build(self, progress: Callable | bool = False) -> int:
        """Encode every segment (bytes held); refuses a cache estimated above ``max_gib``."""
        from tqdm.auto import tqdm

        est = self.estimated_bytes()
        if est > self.config.max_gib * 2**30:
            raise ValueError(f"sliding-window latent cache would take ~{est / 2**30:.1f} GiB for "
                             f"{self.num_frames} frames at stride {self.config.stride} (max_gib "
                             f"{self.config.max_gib:g}); use --window-stride 4 or fewer episodes")
        for i in tqdm(range(len(self.segments)), desc="encode episodes", disable=not progress):
            self.episode(i)
        return sum(e.nbytes() for e in self._cache.values())

    def locate(self, flat: int) -> tuple[int, int]:
        """Flat window index -> (segment, start frame)."""
        seg = int(np.searchsorted(self.cumulative, flat, side="right"))
        before = int(self.cumulative[seg - 1]) if seg else 0
        return seg, (flat - before) * self.config.stride

    def draw(self, rng: np.random.Generator) -> tuple[int, int]:
        """(segment, start) uniform over all windows."""
        return self.locate(int(rng.integers(len(self))))

    def window(self, segment: int, start: int) -> ClipEncoding:
        return compose_window(self.episode(segment), start, self.config.frames)

    def label(self, segment: int, start: int) -> str:
        return f"{self.segments[segment][0]}@{start}"

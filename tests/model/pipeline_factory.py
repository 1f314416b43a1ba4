"""Small synthetic clips, windows, stats and tiny pipelines for the tests of the model pipeline
(codec / text / inputs / training / sampler / predictor / checkpoint). Imported by those tests."""

from __future__ import annotations

import copy
import dataclasses
import hashlib

import numpy as np
import torch

from dtwm_data import keys
from dtwm_data.channels import ChannelStats, layout, onhand_mask
from dtwm_data.clips import ClipSample
from dtwm_data.skeleton import Pinhole


def hand_joints(num_frames: int, rng: np.random.Generator, drift: float = 0.004) -> np.ndarray:
    """(T, 2, 21, 3) joints of two hands in front of the camera, drifting over the clip."""
    base = np.array([[-0.006, 0.002, 0.5], [0.006, 0.002, 0.5]])
    offsets = rng.normal(0, 0.0015, (2, keys.NUM_JOINTS, 3)) * np.array([1, 1, 0])
    t = np.linspace(0, 1, num_frames)[:, None, None, None]
    direction = np.array([[1.0, 0.5, 0.0], [-1.0, 0.5, 0.0]])[None, :, None, :]
    return (base[None, :, None, :] + offsets[None] + drift * t * direction).astype(np.float32)


_SAMPLES: dict = {}  # make_sample's arguments -> the sample it built


def make_sample(seed: int = 0, clip_id: str = "Home/task/ep/000", hw=(120, 160),
                task: str = "pour_water") -> ClipSample:
    """A synthetic clip of ``seed``: drawing its 49 frames is ~0.1 CPU-s, so each distinct
    sample is drawn once per process and every call returns a deep copy (callers may edit it)."""
    key = (seed, clip_id, tuple(hw), task)
    if key not in _SAMPLES:
        _SAMPLES[key] = _draw_sample(seed, clip_id, tuple(hw), task)
    return copy.deepcopy(_SAMPLES[key])


def _draw_sample(seed: int, clip_id: str, hw: tuple[int, int], task: str) -> ClipSample:
    rng = np.random.default_rng(seed)
    n = keys.CLIP_FRAMES
    joints = hand_joints(n, rng)
    cam = Pinhole.wilor_default()
    wrist = cam.project(joints[:, :, 0], hw)  # (T, 2, 2) x, y
    yy, xx = np.mgrid[: hw[0], : hw[1]]
    video = np.empty((n, *hw, 3), dtype=np.uint8)
    for i in range(n):
        img = 140 + 60 * np.sin(xx / 17.0 + i / 9.0)[..., None] * np.array([1.0, 0.7, 0.4])
        for h in range(2):
            x, y = wrist[i, h]
            img[(xx - x) ** 2 + (yy - y) ** 2 < 60] = 20  # dark glove blob
        video[i] = np.clip(img, 0, 255).astype(np.uint8)
    pressure = rng.random((n, 2, keys.GRID_SIZE, keys.GRID_SIZE)).astype(np.float16)
    onhand = onhand_mask()
    pressure[:, ~onhand] = 0
    return ClipSample(
        clip_id=clip_id, episode="Home/task/ep", scene="Home", task=task,
        instruction=keys.instruction_for_task(task), start_frame=0, video=video, pressure=pressure,
        onhand=onhand, joints=joints, joints_valid=np.ones((n, 2), dtype=bool),
        centroids=np.zeros((n, 2, 2), np.float32), centroid_valid=np.zeros((n, 2), bool),
        regions=np.zeros((n, 2, 6, 3), np.float32), timestamps=np.arange(n) / keys.FPS,
    )


def make_stats() -> ChannelStats:
    mean = {h: np.full(layout(h).num_channels, 0.4) for h in keys.HANDS}
    std = {h: np.full(layout(h).num_channels, 0.3) for h in keys.HANDS}
    return ChannelStats(mean=mean, std=std)


class FakeStore:
    """The two methods of ClipStore the trainer uses."""

    def __init__(self, samples):
        self.samples = {s.clip_id: s for s in samples}
        self.clip_ids = list(self.samples)
        self.loads = 0

    def load(self, clip_id, video=True):
        self.loads += 1
        return self.samples[clip_id]


def tiny_pipeline(seed: int = 0, samples=None, anchor: str = "held"):
    """(cfg, model, codec, text encoder, stats) of the tiny preset, fitted PCA codec, seeded.
    ``anchor``: ``ModelConfig.anchor``; 'held' by default (the preset's own), the transformer
    pipeline on its own; 'motion' also gives the pathway the motion code (``motion_inputs``) and
    needs a motion layer (``motion_predictor`` in test_anchoring)."""
    from dtwm_model.network.loading import apply_lora, build_model
    from dtwm_model.network.pipeline_config import DTWMConfig
    from dtwm_model.network.text import PromptEncoder

    cfg = DTWMConfig.tiny()
    if anchor != cfg.model.anchor:  # the motion-anchored model the anchor branch's preset was
        cfg.model = dataclasses.replace(cfg.model, anchor=anchor, tactile=dataclasses.replace(
            cfg.model.tactile, motion_inputs=anchor == "motion"))
    torch.manual_seed(seed)
    model = apply_lora(build_model(cfg.model))
    samples = samples or [make_sample(s) for s in range(2)]
    codec = fitted_codec(cfg, samples)
    text = PromptEncoder(cfg.text, use_disk_cache=False)
    return cfg, model, codec, text, make_stats()


_PCA_FITS: dict = {}  # (codec config, model size, video digests) -> fitted PCA buffers


def fitted_codec(cfg, samples):
    """The PCA codec of ``cfg.codec`` (a DTWMConfig's) fitted on the videos of ``samples`` at
    the model size, a fresh module each call. The fit (two float64 eigendecompositions, about a
    CPU-second) is the bulk of building a tiny pipeline and the same for the same videos, so its
    buffers are computed once per distinct config and videos in this process and loaded into
    the new codec: every call returns what a fresh fit would."""
    from dtwm_model.network.codec import build_codec
    from dtwm_model.network.inputs import frames_to_tensor

    hw = (cfg.height, cfg.width)
    key = (repr(cfg.codec), hw, tuple(hashlib.sha1(np.ascontiguousarray(s.video)).hexdigest()
                                      for s in samples))
    if key not in _PCA_FITS:
        codec = build_codec(cfg.codec).fit(frames_to_tensor(s.video, hw) for s in samples)
        _PCA_FITS[key] = {k: v.clone() for k, v in codec.state_dict().items()}
    return build_codec(cfg.codec, state=_PCA_FITS[key])


def perturb_model(model, scale: float = 0.02, seed: int = 1) -> None:
    """Give zero-initialised parts (skeleton channels, injector) non-zero weights, so tests see
    every pathway at work."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in model.parameters():
            p.add_(torch.randn(p.shape, generator=g) * scale)


def model_batch(cfg, b: int = 2, seed: int = 0, grid: tuple[int, int, int] = (13, 8, 12)):
    """Random float64 transformer inputs for ``DTWMTransformer`` tests: x (B, C, T, H, W),
    text (B, 5, text_dim) and TactileInputs of 49 pixel frames on the (T, H, W) latent grid."""
    from dtwm_model.network.tactile import TactileInputs

    t, h, w = grid
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(b, cfg.in_channels, t, h, w, generator=g, dtype=torch.float64)
    text = torch.randn(b, 5, cfg.transformer.text_dim, generator=g, dtype=torch.float64)
    tac = TactileInputs(
        readings=(torch.randn(b, 49, 138, generator=g, dtype=torch.float64),
                  torch.randn(b, 49, 147, generator=g, dtype=torch.float64)),
        centroids=torch.rand(b, t, 2, 2, generator=g, dtype=torch.float64),
        valid=torch.ones(b, t, 2, dtype=torch.bool))
    return x, text, tac

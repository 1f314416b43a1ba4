"""Sliding windows from the per-episode latent cache: exactness against direct encoding, start
coverage, segments and the trainer's window path."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import torch
from pipeline_factory import make_sample, tiny_pipeline

from dtwm_data import keys
from dtwm_model.network.inputs import InputBuilder
from dtwm_model.training.latent_windows import LatentWindows, WindowConfig, episode_segments

N = keys.CLIP_FRAMES


class EpisodeStore:
    """Clips 0..n-1 of one episode ('Home/t/ep') plus one clip of another, with real start
    frames (ClipStore's load / meta)."""

    def __init__(self, n: int = 2):
        self.samples = {}
        for i in range(n):
            s = make_sample(i, clip_id=f"Home/t/ep/{i:03d}")
            self.samples[s.clip_id] = dataclasses.replace(s, episode="Home/t/ep", start_frame=i * N)
        other = make_sample(9, clip_id="Home/t/other/000")
        self.samples[other.clip_id] = dataclasses.replace(other, episode="Home/t/other")
        self.clip_ids = list(self.samples)
        self.loads = 0

    def meta(self, clip_id):
        s = self.samples[clip_id]
        return {"episode": s.episode, "start_frame": s.start_frame, "task": s.task, "instruction": s.instruction}

    def load(self, clip_id, video=True):
        self.loads += 1
        return self.samples[clip_id]


def window_sample(store, start: int):
    """The ClipSample of frames start .. start + 48 of episode 'Home/t/ep', cut from its clips."""
    clips = [store.samples[c] for c in store.clip_ids if c.startswith("Home/t/ep/")]
    cat = {f: np.concatenate([getattr(s, f) for s in clips])[start: start + N]
           for f in ("video", "pressure", "joints", "joints_valid")}
    return dataclasses.replace(clips[0], clip_id=f"window@{start}", start_frame=start, **cat)


@pytest.fixture(scope="module")
def pipeline():
    cfg, model, codec, text, stats = tiny_pipeline()
    return cfg, model, codec, stats


@pytest.fixture(scope="module")
def anchored_windows(pipeline):
    cfg, model, codec, stats = pipeline
    builder = InputBuilder(codec, stats, (cfg.height, cfg.width), pathway=model.tactile, anchored=True)
    store = EpisodeStore(2)
    return builder, store, LatentWindows(builder, store, store.clip_ids)


@pytest.mark.parametrize("start", [0, 13, 30, 49])
def test_window_from_cache_equals_direct_encoding(anchored_windows, start):
    builder, store, windows = anchored_windows
    seg = next(i for i, (ep, _) in enumerate(windows.segments) if ep == "Home/t/ep")
    got = windows.window(seg, start)
    want = builder.encode_clip(window_sample(store, start))
    for name in ("latents", "skeleton", "holds", "centroids"):
        torch.testing.assert_close(getattr(got, name), getattr(want, name), rtol=0, atol=2e-5)
    assert torch.equal(got.valid, want.valid)
    for r_got, r_want in zip(got.readings, want.readings):
        torch.testing.assert_close(r_got, r_want, rtol=0, atol=0)
    assert got.prompt == want.prompt
    # and what the transformer is fed from it at a K
    a, b = builder.training_inputs(got, 12), builder.training_inputs(want, 12)
    for name in ("reference", "skeleton", "latents", "mask"):
        torch.testing.assert_close(getattr(a, name), getattr(b, name), rtol=0, atol=2e-5)


def test_starts_cover_every_frame_and_stride_restricts_them(pipeline):
    cfg, model, codec, stats = pipeline
    builder = InputBuilder(codec, stats, (cfg.height, cfg.width))
    store = EpisodeStore(2)
    windows = LatentWindows(builder, store, store.clip_ids)
    # episode of 98 frames: starts 0..49; the one-clip episode: start 0
    assert sorted(windows.counts.tolist()) == [1, 50] and len(windows) == 51
    starts = {windows.locate(j) for j in range(len(windows))}
    seg = next(i for i, (ep, _) in enumerate(windows.segments) if ep == "Home/t/ep")
    assert {s for g, s in starts if g == seg} == set(range(50))  # non-multiples of 49 included
    rng = np.random.default_rng(0)
    drawn = [windows.draw(rng)[1] for _ in range(400)]
    assert any(s % 49 for s in drawn) and any(s % 4 for s in drawn)
    wide = LatentWindows(builder, store, store.clip_ids, WindowConfig(stride=4))
    assert {s for j in range(len(wide)) for g, s in [wide.locate(j)] if g == seg} == set(range(0, 50, 4))
    assert list(wide.episode(seg).video) == [0]  # one phase cached
    with pytest.raises(ValueError, match="phase"):
        wide.window(seg, 13)
    with pytest.raises(ValueError, match="stride"):
        WindowConfig(stride=3)


def test_segments_split_at_missing_clips():
    store = EpisodeStore(3)
    segs = episode_segments(store, ["Home/t/ep/002", "Home/t/ep/000", "Home/t/other/000"])
    assert segs == [("Home/t/ep", ["Home/t/ep/000"]), ("Home/t/ep", ["Home/t/ep/002"]),
                    ("Home/t/other", ["Home/t/other/000"])]


def test_trainer_draws_windows_and_trains(pipeline, tmp_path):
    from dtwm_model.network.text import PromptEncoder
    from dtwm_model.training.trainer import Trainer

    cfg, model, codec, stats = pipeline
    cfg = dataclasses.replace(cfg)
    text = PromptEncoder(cfg.text, use_disk_cache=False)
    cfg.train = dataclasses.replace(cfg.train, batch_size=2, log_every=1, save_every=100)
    builder = InputBuilder(codec, stats, (cfg.height, cfg.width), pathway=model.tactile, anchored=True)
    store = EpisodeStore(2)
    windows = LatentWindows(builder, store, store.clip_ids)
    trainer = Trainer(cfg, model, builder, text, store, store.clip_ids, tmp_path, stats=stats, windows=windows)
    trainer.pre_encode(progress=False)
    assert store.loads == 3  # each clip read once, by the episode encoding
    trainer.train(2, progress=False)
    assert store.loads == 3
    assert all("@" in label for label in trainer.last_batch_ids)
    log = [json.loads(x) for x in (tmp_path / "training_log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in log] == [1, 2] and all(np.isfinite(r["loss"]) for r in log)

"""Predictor from a tiny random checkpoint written in the real layout."""

from __future__ import annotations

import numpy as np
import pytest
from pipeline_factory import make_sample, perturb_model, tiny_pipeline

from dtwm_data import keys
from dtwm_data.clip_window import window_from_clip
from dtwm_model import checkpoint as ckpt
from dtwm_model.inference.predictor import Predictor


@pytest.fixture(scope="module")
def checkpoint_dir(tmp_path_factory):
    path = tmp_path_factory.mktemp("ckpt")
    cfg, model, codec, text, stats = tiny_pipeline()
    perturb_model(model)
    ckpt.save_checkpoint(path, model, cfg, stats=stats, codec=codec, text=text)
    return path


def test_predict_frames_and_timings(checkpoint_dir, tmp_path):
    p = Predictor.from_checkpoint(checkpoint_dir, num_inference_steps=3, cache_dir=tmp_path)
    assert p.cfg.sampler.num_inference_steps == 3
    window = window_from_clip(make_sample(0))
    out = p.predict(window)
    assert out.frames.shape == (keys.PREDICT_FRAMES, 96, 128, 3) and out.frames.dtype == np.uint8
    assert out.timings["model_calls"] == 3
    for stage in ("text", "inputs", "cache", "denoise", "decode", "total"):
        assert out.timings[stage] >= 0
    assert out.prompt == keys.instruction_for_task("pour_water")
    again = p.predict(window)
    assert np.array_equal(out.frames, again.frames)  # the configured seed makes it repeatable
    assert not np.array_equal(out.frames, p.predict(window_from_clip(make_sample(1))).frames)


def test_overrides_reach_the_model(checkpoint_dir, tmp_path):
    p = Predictor.from_checkpoint(checkpoint_dir, footprint_sigma=2.0, tactile_scale=0.0,
                                  guidance_scale=1.0, cache_dir=tmp_path)
    assert p.model.tactile.sigma == 2.0 and float(p.model.tactile.scale) == 0.0
    assert not p.model.training
    with pytest.raises(TypeError, match="unknown predictor setting"):
        Predictor.from_checkpoint(checkpoint_dir, cache_dir=tmp_path, num_steps=3)


def test_the_live_model_runs_the_sampler_defaults_the_node_reads(checkpoint_dir, tmp_path):
    """One rule, two readers: the checkpoint's sampler defaults (torch-free, the node's
    parameters) are what a loaded predictor's model runs with, nulls resolved the same way."""
    import dataclasses

    cfg = ckpt.read_config(checkpoint_dir)
    assert cfg.sampler.footprint_sigma is None and cfg.sampler.tactile_scale is None
    cfg.model.tactile = dataclasses.replace(cfg.model.tactile, scale=0.5, sigma_eval=2.5)
    given = dataclasses.replace(cfg.sampler, footprint_sigma=1.5, tactile_scale=0.25)
    for folder, sampler in (("nulls", cfg.sampler), ("set", given)):
        cfg.sampler = sampler
        _, model, codec, text, stats = tiny_pipeline()
        ckpt.save_checkpoint(tmp_path / folder, model, cfg, stats=stats, codec=codec, text=text)
        defaults = ckpt.sampler_defaults(tmp_path / folder)
        p = Predictor.from_checkpoint(tmp_path / folder, cache_dir=tmp_path)
        assert p.model.tactile.sigma == defaults["footprint_sigma"]
        assert float(p.model.tactile.scale) == defaults["tactile_scale"]
        assert (p.cfg.sampler.num_inference_steps, p.cfg.sampler.guidance_scale) == \
            (defaults["num_inference_steps"], defaults["guidance_scale"])
    assert ckpt.sampler_defaults(tmp_path / "nulls")["tactile_scale"] == 0.5
    assert ckpt.sampler_defaults(tmp_path / "set")["footprint_sigma"] == 1.5


def test_lora_checkpoint_needs_the_backbone(checkpoint_dir, tmp_path):
    import dataclasses

    from dtwm_model.network.config import LoRAConfig
    from dtwm_model.network.loading import apply_lora, build_model

    cfg, _, codec, text, stats = tiny_pipeline()
    cfg.model = dataclasses.replace(cfg.model, lora=LoRAConfig(rank=2, alpha=2.0))
    ckpt.save_checkpoint(tmp_path / "lora", apply_lora(build_model(cfg.model)), cfg, stats=stats,
                         codec=codec, text=text)
    with pytest.raises(FileNotFoundError, match="Wan2.2-Fun-5B-InP"):
        Predictor.from_checkpoint(tmp_path / "lora")
    p = Predictor.from_checkpoint(tmp_path / "lora", random_backbone=True, num_inference_steps=1,
                                  cache_dir=tmp_path)
    assert p.predict(window_from_clip(make_sample(2))).frames.shape[0] == keys.PREDICT_FRAMES


@pytest.mark.skipif(not ckpt.is_checkpoint(ckpt.bundled_checkpoint()), reason="bundled default not trained yet")
def test_bundled_default_loads(tmp_path):
    p = Predictor.from_checkpoint(None, num_inference_steps=2, cache_dir=tmp_path)
    frames = p.predict(window_from_clip(make_sample(0))).frames
    assert frames.shape == (keys.PREDICT_FRAMES, p.cfg.height, p.cfg.width, 3)
    assert p.publish_hw == (144, 192)  # what the node publishes it at (frames_size "checkpoint")


def test_predict_command_writes_video_and_contact_sheet(checkpoint_dir, tmp_path):
    import cv2
    from pipeline_factory import FakeStore

    from dtwm_model.inference.prediction_io import predict_clip

    p = Predictor.from_checkpoint(checkpoint_dir, num_inference_steps=2, cache_dir=tmp_path)
    sample = make_sample(0, clip_id="Home/pour/ep/000")
    record = predict_clip(p, FakeStore([sample]), sample.clip_id, tmp_path / "out", 12, columns=4,
                          frames_size="model")
    folder = tmp_path / "out" / "Home__pour__ep__000"
    cap = cv2.VideoCapture(str(folder / "predicted.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == keys.PREDICT_FRAMES
    cap.release()
    sheet = cv2.imread(str(folder / "contact_sheet.png"))
    # three rows of 96-px frames with a 16-px title bar each; 4 tiles of frame + 48-px panel + gap
    assert sheet.shape[0] == 3 * (96 + 16) and sheet.shape[1] == 4 * (128 + 48 + 4)
    assert np.isfinite(record["psnr"]) and (folder / "prediction.json").is_file()
    raw = np.load(folder / "predicted_frames.npz")  # lossless: the exact published frames
    again = p.predict(window_from_clip(sample, 12), 12).frames
    assert raw["frames"].dtype == np.uint8 and np.array_equal(raw["frames"], again)
    assert raw["frame_index"].tolist() == list(range(13, 49))
    # by default at the size the checkpoint names, as the node publishes: frame K's detail kept
    default = predict_clip(p, FakeStore([sample]), sample.clip_id, tmp_path / "default", 12, columns=4)
    big = np.load(tmp_path / "default" / "Home__pour__ep__000" / "predicted_frames.npz")["frames"]
    assert p.publish_hw == (144, 192) and default["frames_hw"] == [144, 192]
    assert np.array_equal(big, p.predict(window_from_clip(sample, 12), 12, out_hw=(144, 192)).frames)
    with pytest.raises(ValueError, match="frames size 'huge'"):
        predict_clip(p, FakeStore([sample]), sample.clip_id, tmp_path / "bad", 12, columns=4, frames_size="huge")


def test_several_samples_come_from_one_batched_call_with_different_noise(checkpoint_dir, tmp_path):
    import torch

    p = Predictor.from_checkpoint(checkpoint_dir, num_inference_steps=2, guidance_scale=2.0,
                                  cache_dir=tmp_path)
    window = window_from_clip(make_sample(0))
    one = p.predict(window, generator=torch.Generator().manual_seed(5))
    three = p.predict(window, generator=torch.Generator().manual_seed(5), num_samples=3)
    assert one.samples is None
    assert three.samples.shape == (3, keys.PREDICT_FRAMES, 96, 128, 3)
    assert three.timings["model_calls"] == 2  # one batched call per step (guidance batched too)
    assert np.array_equal(three.frames, three.samples[0])
    # the first row of the batch draws the same noise as a single sample
    assert np.abs(three.samples[0].astype(int) - one.frames).max() <= 1
    assert not np.array_equal(three.samples[1], three.samples[2])


def test_output_hw_is_the_one_frames_size_rule(checkpoint_dir, tmp_path):
    """The spec resolved against the predictor: "checkpoint" reads its publish size, and a
    stand-in without one (a predictor of one size) gets the model resolution."""
    from types import SimpleNamespace

    from dtwm_model.inference.frames_size import output_hw

    p = Predictor.from_checkpoint(checkpoint_dir, cache_dir=tmp_path)
    assert output_hw(p, "checkpoint", (480, 640)) == p.publish_hw
    assert output_hw(p, "camera", (480, 640)) == (480, 640)
    assert output_hw(p, "model", (480, 640)) is None
    assert output_hw(SimpleNamespace(), "checkpoint", (480, 640)) is None
    assert output_hw(SimpleNamespace(publish_hw=(144, 192)), "checkpoint", (480, 640)) == (144, 192)
    with pytest.raises(ValueError, match="frames size"):
        output_hw(p, "huge", (480, 640))

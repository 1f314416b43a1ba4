"""The transformer anchored on the motion forecast (issue #26): the reference, the switch, the twin."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from pipeline_factory import make_sample, perturb_model, tiny_pipeline

from dtwm_data import keys
from dtwm_data.clip_window import window_from_clip
from dtwm_data.motion_features import feature_size
from dtwm_model.inference.anchoring import motion_anchor
from dtwm_model.inference.motion import MotionConfig, MotionLayer
from dtwm_model.inference.predictor import Predictor
from dtwm_model.network.config import ModelConfig
from dtwm_model.network.inputs import InputBuilder, frames_to_tensor, to_uint8
from dtwm_model.network.tactile import HAND_CODE_SIZE
from dtwm_model.training.build import TrainOptions, motion_anchor_layer


def moving_layer(touch: bool = True, right: float = 0.05) -> MotionLayer:
    """A motion layer that moves every hand ``right`` of the width to the right, surely."""
    cfg = MotionConfig(hidden=16, touch=touch)
    layer = MotionLayer(cfg, feature_size(cfg.history, cfg.touch))
    layer.hands.net[-1].bias.data[1::2] = right
    layer.hands.spread_net[-1].bias.data.fill_(-20.0)  # sure of it: the gate keeps the move
    return layer.eval().requires_grad_(False)


def motion_predictor(twin: bool = False, seed: int = 0) -> Predictor:
    """An untrained motion-anchored tiny predictor with a moving layer."""
    cfg, model, codec, text, stats = tiny_pipeline(seed, anchor="motion")
    predictor = Predictor(cfg, model.eval().requires_grad_(False), codec, text, stats)
    predictor.motion_layer, predictor.use_motion = moving_layer(), True
    predictor.vision_layer = moving_layer(touch=False, right=0.02) if twin else None
    return predictor.configure()


def test_the_tiny_preset_holds_frame_k_and_an_older_config_reads_as_held():
    tiny = ModelConfig.preset("tiny")
    # the anchored pilot was negative (experiments/anchored_pilot/): the preset stays 'held'
    assert tiny.anchor == "held" and not tiny.tactile.motion_inputs
    motion = dataclasses.replace(tiny, anchor="motion", tactile=dataclasses.replace(tiny.tactile, motion_inputs=True))
    old = motion.to_dict()
    del old["anchor"], old["tactile"]["motion_inputs"]  # a config.json written before the fields
    read = ModelConfig.from_dict(old)
    assert read.anchor == "held" and not read.tactile.motion_inputs
    assert ModelConfig.from_dict(motion.to_dict()).anchor == "motion"
    with pytest.raises(ValueError, match="ModelConfig.anchor"):
        dataclasses.replace(tiny, anchor="camera")


def test_an_untrained_transformer_returns_the_motion_forecast_exactly():
    predictor = motion_predictor()
    window = window_from_clip(make_sample(0))
    motion = predictor.configure(world_model="motion").predict(window)
    held = predictor.configure(world_model="held").predict(window)
    assert not np.array_equal(motion.frames, held.frames)  # the layer does move the hands
    full = predictor.configure(world_model="full").predict(window)
    assert full.world_model == "full" and np.array_equal(full.frames, motion.frames)
    for hw in ((144, 192), (120, 160)):  # also at an output size above and beside the model's
        big = predictor.configure(world_model="full").predict(window, out_hw=hw).frames
        assert big.shape == (keys.PREDICT_FRAMES, *hw, 3)
        assert np.array_equal(big, predictor.configure(world_model="motion").predict(window, out_hw=hw).frames)


def test_a_trained_transformer_changes_the_forecast_inside_the_hands_too():
    predictor = motion_predictor()
    window = window_from_clip(make_sample(0))
    motion = predictor.configure(world_model="motion").predict(window).frames
    perturb_model(predictor.model, scale=0.05)
    full = predictor.configure(world_model="full").predict(window).frames
    dark = motion.mean(-1) < 64  # the hands' pixels of the forecast
    change = np.abs(full.astype(int) - motion).max(-1)
    assert dark.any() and change[dark].max() > 0  # no guard keeps the transformer out of the hands


def test_held_is_frame_k_and_motion_skips_the_transformer():
    predictor = motion_predictor()
    window = window_from_clip(make_sample(1))
    held = predictor.configure(world_model="held").predict(window, out_hw=(120, 160))
    k_frame = to_uint8(frames_to_tensor(np.asarray(window.frames)[-1:], (120, 160)))[0]
    assert held.world_model == "held" and all(np.array_equal(f, k_frame) for f in held.frames)

    def refuse(*a, **k):
        raise AssertionError("the motion world model ran the sampler")

    predictor.sampler = refuse
    predictor.configure(world_model="motion")
    predictor.sampler = refuse  # configure rebuilt it
    out = predictor.predict(window)
    assert out.world_model == "motion" and "denoise" not in out.timings


def test_the_switch_refuses_what_the_checkpoint_cannot_serve_and_keeps_its_setting():
    predictor = motion_predictor()
    with pytest.raises(ValueError, match="world_model must be one of"):
        predictor.configure(world_model="camera")
    with pytest.raises(ValueError, match="vision-only twin"):
        predictor.configure(tactile_scale=0.0)
    assert float(predictor.model.tactile.scale) == 1.0 and predictor.world_model == "full"
    predictor.configure(world_model="held", tactile_scale=0.0)  # frame K reads no glove: served
    with pytest.raises(ValueError, match="motion=False"):
        predictor.configure(motion=False)
    bare = motion_predictor()
    bare.motion_layer = None
    with pytest.raises(ValueError, match="no motion layer"):
        bare.configure(world_model="motion")


def test_tactile_scale_zero_predicts_with_the_vision_only_twin():
    predictor = motion_predictor(twin=True)
    window = window_from_clip(make_sample(0))
    touch = predictor.configure(world_model="motion").predict(window).frames
    assert predictor.active_motion_layer is predictor.motion_layer
    touchless = predictor.configure(tactile_scale=0.0).predict(window).frames
    assert predictor.active_motion_layer is predictor.vision_layer
    assert not np.array_equal(touch, touchless)  # the twin moves the hands 2%, not 5%


def test_training_and_prediction_build_the_same_reference():
    cfg, model, codec, _, stats = tiny_pipeline(anchor="motion")
    layer = moving_layer()
    builder = InputBuilder(codec, stats, (cfg.height, cfg.width), pathway=model.tactile, anchored=True,
                           motion_layer=layer, anchor_ks=(8, 12), anchor_fn=motion_anchor)
    sample = make_sample(2)
    enc = builder.encode_clip(sample)
    assert enc.anchor_latents.shape[0] == 2 and enc.anchor_hands.shape == (2, 2, HAND_CODE_SIZE)
    for k in (8, 12):
        train = builder.training_inputs(enc, k)
        window = window_from_clip(sample, k)
        anchor, _ = motion_anchor(layer, window, k, builder.hw, builder.num_frames - k - 1)
        serve = builder.window_inputs(window, k, anchor)
        assert torch.allclose(train.reference, serve.reference, atol=1e-4)
        assert torch.equal(train.tactile.motion, serve.tactile.motion)
    held = InputBuilder(codec, stats, builder.hw, pathway=model.tactile, anchored=True).window_inputs(
        window_from_clip(sample, 12), 12)
    assert not torch.allclose(held.reference, serve.reference, atol=1e-3)  # the hands did move
    with pytest.raises(ValueError, match="no motion anchor for K=16"):
        builder.training_inputs(enc, 16)


def test_the_motion_code_enters_the_pathway_through_a_zero_map_so_old_weights_load():
    cfg, model, codec, text, stats = tiny_pipeline(anchor="motion")
    assert model.tactile.embedding.motion_map is not None
    old_cfg = dataclasses.replace(cfg.model.tactile, motion_inputs=False)
    from dtwm_model.network.loading import build_model, load_trainable_state_dict, trainable_state_dict

    old = build_model(dataclasses.replace(cfg.model, tactile=old_cfg))
    assert old.tactile.embedding.motion_map is None
    names = set(trainable_state_dict(model)) - set(trainable_state_dict(old))
    assert names == {"tactile.embedding.motion_map.weight"}  # the only new parameter
    builder = InputBuilder(codec, stats, (cfg.height, cfg.width), pathway=model.tactile, anchored=True)
    window = window_from_clip(make_sample(0))
    inputs = builder.window_inputs(window, 12)
    code = torch.randn(1, 2, HAND_CODE_SIZE)
    emb = model.tactile.embedding
    last = torch.tensor([3])
    untrained = emb(inputs.tactile.readings, last, motion=code)
    assert torch.equal(untrained, emb(inputs.tactile.readings, last))
    with torch.no_grad():
        emb.motion_map.weight.normal_()
    assert not torch.allclose(emb(inputs.tactile.readings, last, motion=code), untrained)
    load_trainable_state_dict(old, trainable_state_dict(old), source="old")  # loads as before


def test_training_a_motion_anchored_model_needs_its_motion_layer_first(tmp_path):
    cfg = tiny_pipeline(anchor="motion")[0]
    args = TrainOptions(clips=tmp_path / "clips", out=tmp_path / "out")
    with pytest.raises(FileNotFoundError, match="fit it first"):
        motion_anchor_layer(cfg, args)
    (tmp_path / "motion_src").mkdir()
    moving_layer().save(tmp_path / "motion_src")
    with pytest.raises(ValueError, match="not supported with sliding windows"):
        motion_anchor_layer(cfg, dataclasses.replace(args, motion=tmp_path / "motion_src", windows="sliding"))
    args = dataclasses.replace(args, motion=tmp_path / "motion_src")
    assert isinstance(motion_anchor_layer(cfg, args), MotionLayer)
    assert (tmp_path / "out" / "motion.safetensors").is_file()  # the checkpoint keeps its layer
    assert motion_anchor_layer(dataclasses.replace(cfg, model=dataclasses.replace(cfg.model, anchor="held")),
                               args) is None

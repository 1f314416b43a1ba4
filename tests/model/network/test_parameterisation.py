"""Anchored x0 prediction: an untrained model reproduces the held frame K exactly."""

from __future__ import annotations

import numpy as np
import torch
from pipeline_factory import make_sample, perturb_model, tiny_pipeline

from dtwm_data import keys
from dtwm_data.clip_window import window_from_clip
from dtwm_model.inference.predictor import Predictor
from dtwm_model.network.inputs import frames_to_tensor, to_uint8
from dtwm_model.network.parameterisation import predicted_x0, velocity


def _held(sample, hw):
    frame_k = to_uint8(frames_to_tensor(sample.video[keys.OBSERVED_K:keys.OBSERVED_K + 1], hw))
    return np.repeat(frame_k, keys.PREDICT_FRAMES, axis=0)


def test_untrained_model_equals_the_held_frame():
    cfg, model, codec, text, stats = tiny_pipeline()
    assert cfg.model.prediction == "x0_anchored"
    predictor = Predictor(cfg, model.eval(), codec, text, stats)
    sample = make_sample(3)
    window = window_from_clip(sample)
    held = _held(sample, (cfg.height, cfg.width))
    for steps in (1, 4):  # the mean prediction and multi-step sampling
        predictor.configure(num_inference_steps=steps)
        assert np.array_equal(predictor.predict(window).frames, held), steps
    # at the camera's own resolution the held frame keeps its full detail
    big = predictor.predict(window, out_hw=sample.video.shape[1:3]).frames
    assert np.array_equal(big, np.repeat(sample.video[keys.OBSERVED_K:keys.OBSERVED_K + 1], 36, axis=0))


def test_a_trained_output_layer_moves_away_from_the_held_frame():
    cfg, model, codec, text, stats = tiny_pipeline()
    perturb_model(model, scale=0.05)
    predictor = Predictor(cfg, model.eval(), codec, text, stats).configure(num_inference_steps=1)
    sample = make_sample(3)
    frames = predictor.predict(window_from_clip(sample)).frames
    assert not np.array_equal(frames, _held(sample, (cfg.height, cfg.width)))


def test_velocity_and_x0_agree():
    g = torch.Generator().manual_seed(0)
    x_t, out, anchor = (torch.randn(2, 3, 4, 2, 2, generator=g, dtype=torch.float64) for _ in range(3))
    sigma = torch.tensor([0.3, 0.9], dtype=torch.float64)
    s = sigma.view(-1, 1, 1, 1, 1)
    for kind in ("velocity", "x0_anchored"):
        x0 = predicted_x0(kind, out, x_t, sigma, anchor)
        torch.testing.assert_close(x_t - s * velocity(kind, out, x_t, sigma, anchor), x0)
    torch.testing.assert_close(predicted_x0("x0_anchored", out, x_t, sigma, anchor), anchor + out)


def test_fresh_anchored_transformer_outputs_zero():
    from pipeline_factory import model_batch

    from dtwm_model.network.config import ModelConfig
    from dtwm_model.network.dtwm import DTWMTransformer

    cfg = ModelConfig.preset("tiny")
    model = DTWMTransformer(cfg).double().eval()
    assert not model.transformer.proj_out.weight.any() and not model.transformer.proj_out.bias.any()
    x, text, tac = model_batch(cfg, 1, 0, (13, 8, 12))
    assert not model(x, 700.0, text, 12, tac).any()

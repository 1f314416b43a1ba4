"""experiments/transformer_hands: the readout starts as the hand head's forecast, the gate is the
motion layer's, and the tap keeps the tokens the transformer's head reads."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from dtwm_data import keys
from experiments.transformer_hands import fit


def test_an_untrained_readout_returns_the_heads_forecast():
    torch.manual_seed(0)
    model = fit.HandReadout(dim=16, num_frames=3)
    pos = fit.token_positions((3, 2, 4), 24)
    mean = torch.randn(5, keys.PREDICT_FRAMES, 2)
    corr = model(torch.randn(5, 24, 16), pos, torch.tensor([0, 1, 0, 1, 1]), torch.rand(5, 2), mean)
    assert corr.shape == (5, keys.PREDICT_FRAMES, 2) and torch.count_nonzero(corr) == 0


def test_token_positions_are_row_major_frame_row_column():
    pos = fit.token_positions((2, 2, 3), 12)
    assert pos.shape == (12, 3)
    np.testing.assert_allclose(pos[4].numpy(), [0.0, 0.75, 0.5])  # frame 0, row 1, column 1
    np.testing.assert_allclose(pos[6].numpy(), [1.0, 0.25, 1 / 6])  # frame 1, row 0, column 0


def test_the_gate_is_the_motion_layers():
    from dtwm_model.checkpoint import bundled_checkpoint
    from dtwm_model.inference.motion import MotionLayer

    layer = MotionLayer.load(bundled_checkpoint())
    x = torch.randn(4, layer.num_features)
    mean = layer.hands(x).numpy()
    expected = layer.hands.expected_error(x).numpy()
    np.testing.assert_allclose(fit.gated(mean, expected, layer.cfg.confidence_gate),
                               layer.hands.move(x).numpy(), rtol=1e-4, atol=1e-7)


def test_errors_and_the_episode_interval():
    truth = np.zeros((4, keys.PREDICT_FRAMES, 2), np.float32)
    pred = truth.copy()
    pred[..., 0] = 1.0 / fit.PX[0]  # one pixel off, down the image
    ok = np.ones((4, keys.PREDICT_FRAMES), bool)
    ok[3] = False  # a hand never seen again does not count
    e = fit.errors_px(pred, truth, ok, np.array([0, 0, 1, 1]))
    np.testing.assert_allclose(e["per"], 1.0, rtol=1e-5)
    assert list(e["episode"]) == [0, 0, 1]
    mean, lo, hi = fit.episode_ci(np.array([1.0, 3.0, 2.0]), np.array([0, 0, 1]))
    assert mean == 2.0 and lo <= mean <= hi


def test_the_tap_keeps_the_tokens_of_one_step_and_the_window_fills_as_the_node(tmp_path):
    from dtwm_data.episode import read_episode
    from dtwm_data.joints import fill_until
    from dtwm_data.synth import SynthConfig, synthesize_corpus
    from dtwm_model.inference.predictor import Predictor
    from experiments.transformer_hands.extract import TokenTap, episode_window

    (path,) = synthesize_corpus(tmp_path / "c", config=SynthConfig(episodes=1, seed=2, frames=(60, 60)))
    ep = read_episode(path, check_video=False, load_raw=False)
    frames = np.stack(list(ep.iter_frames()))
    win = episode_window(ep, frames, 5, keys.OBSERVED_K)
    joints, valid = fill_until(ep.joints, ep.joints_valid, 5, 5 + keys.OBSERVED_K)
    np.testing.assert_array_equal(win.joints_valid, valid)
    assert win.frames.shape[0] == keys.OBSERVED_K + 1
    pred = Predictor.from_checkpoint(None)
    tap = TokenTap(pred.model)
    out = pred.predict(win, keys.OBSERVED_K)
    n, h, w = tap.grid
    dim = pred.model.transformer.config.num_attention_heads * pred.model.transformer.config.attention_head_dim
    assert tap.tokens.shape == (1, n * h * w, dim) and torch.isfinite(tap.tokens).all()
    assert tap.inputs.shape[-1] == dim
    assert out.frames.shape[0] == keys.PREDICT_FRAMES  # the prediction itself is untouched


def test_candidates_are_the_saturated_blobs_nearest_the_hand_first():
    from experiments.transformer_hands import candidates as cand
    from experiments.transformer_hands.saturation import MAP_HW, hand_crops

    sat = np.zeros(MAP_HW, np.float32)
    sat[10:14, 40:44] = 0.9  # a blob centred at (12, 42) in map cells
    sat[30:32, 8:10] = 0.8  # a smaller one at (31, 9)
    sat[0:2, 0:2] = 0.3  # too dull to count
    blobs = cand.candidates(sat)
    assert len(blobs) == 2
    hand = np.array([[31.0 / MAP_HW[0], 9.0 / MAP_HW[1]]], np.float32)  # at the small blob
    f = cand.hand_candidates(sat[None], np.array([0]), hand).reshape(cand.NEAREST, 4)
    np.testing.assert_allclose(f[0, :2], 0.0, atol=0.2)  # the nearest: where the hand is
    assert f[1, 0] < 0 and f[1, 1] > 0  # the other: up and to the right
    assert list(f[:, 3]) == [1.0, 1.0, 0.0]  # two present, the third slot empty
    crop = hand_crops(sat[None], np.array([0]), hand)[0]
    assert crop[MAP_HW[0] // 2, MAP_HW[1] // 2] == 0.8  # the crop is centred on the hand


def test_train_epochs_learns_a_correction_the_data_hold_and_keeps_the_best_epoch():
    rng = np.random.default_rng(0)

    def data(n, episodes):
        mean = rng.normal(0, 0.05, (n, keys.PREDICT_FRAMES, 2)).astype(np.float32)
        return {"w": np.arange(n), "h": np.zeros(n, np.int64), "mean": mean, "truth": mean + 0.02,
                "ok": np.ones((n, keys.PREDICT_FRAMES), bool), "episode": np.arange(n) % episodes}

    s, v = data(256, 8), data(64, 4)
    bias = torch.nn.Parameter(torch.zeros(keys.PREDICT_FRAMES, 2))
    model = torch.nn.Module()
    model.bias = bias
    lines = []
    history = fit.train_epochs(model, lambda d, j: bias.expand(len(j), -1, -1), s, v, epochs=8, lr=0.01,
                               weight_decay=0.0, keep_best=True, log=lines.append)
    assert len(history) == len(lines) == 8
    start = fit.errors_px(v["mean"], v["truth"], v["ok"], v["episode"])["per"].mean()
    assert min(history) < 0.2 * start  # the constant offset is learnt
    best = fit.errors_px(fit.corrected(lambda d, j: bias.expand(len(j), -1, -1), v), v["truth"], v["ok"],
                         v["episode"])["per"].mean()
    assert best == pytest.approx(min(history), rel=1e-5)  # the best epoch's weights are kept

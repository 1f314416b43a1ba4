"""The motion layer: measurement, composition, fitting, the checkpoint file, the predictor."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
import torch

from dtwm_data import keys
from dtwm_model.motion import (
    MotionConfig, MotionLayer, blur_frames, fill_behind, grey, hand_masks, has_motion,
    layered_frames, phase_shifts, shift_frames,
)
from dtwm_model.motion_training import fit_camera, fit_hand_head


def _texture(h=64, w=80, seed=0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    small = torch.rand(3, h // 4, w // 4, generator=g) * 1.2 - 0.2
    return torch.nn.functional.interpolate(small[None], size=(h, w), mode="bilinear")[0].clamp(-1, 1)


def _scene(k=12, h=64, w=80):
    """Frames 0..K of a bright texture with one dark 'hand' square at rows 20-30, cols 30-40."""
    video = _texture(h, w)[:, None].repeat(1, k + 1, 1, 1).clone()
    video[:, :, 20:30, 30:40] = -0.9
    return video


def test_phase_shifts_measure_the_shift_that_shift_frame_applies():
    frame = _texture(96, 128)
    moved = shift_frames(frame, torch.tensor([[3 / 96, -5 / 128]]))[0]  # 3 rows down, 5 left
    got = phase_shifts(grey(torch.stack([frame, moved], 1)), 0, range(1, 2))[0]
    assert torch.allclose(got * torch.tensor([96.0, 128.0]), torch.tensor([3.0, -5.0]), atol=0.3)


def test_an_untrained_motion_layer_returns_frame_k_exactly():
    video, k, cfg = _scene(), 12, MotionConfig()
    masks = hand_masks(video[:, k], torch.tensor([[0.39, 0.44], [0.5, 0.5]]), [True, False], cfg)
    assert masks[0].sum() == 100 and not masks[1].any()
    held = video[:, k:k + 1].repeat(1, cfg.horizon, 1, 1)
    zeros = torch.zeros(2, cfg.horizon, 2), torch.zeros(cfg.horizon, 2), torch.zeros(cfg.horizon, 2)
    for model_frames in (None, held):
        out = layered_frames(video, k, masks, *zeros, cfg, model_frames)
        assert torch.equal(out, held)


def test_a_moved_hand_keeps_its_whole_shape_and_its_hole_is_filled_from_earlier_frames():
    video, k, cfg = _scene(), 12, MotionConfig()
    bg = _texture()
    video[:, :5] = bg[:, None]  # the hand arrived at frame 5: the background behind it was seen
    masks = hand_masks(video[:, k], torch.tensor([[0.39, 0.44], [0, 0]]), [True, False], cfg)
    hands = torch.zeros(2, cfg.horizon, 2)
    hands[0, :, 1] = 8 / 80  # 8 columns right at every predicted frame
    out = layered_frames(video, k, masks, hands, torch.zeros(cfg.horizon, 2), torch.zeros(cfg.horizon, 2), cfg)
    last = out[:, -1]
    assert torch.equal(last[:, 20:30, 38:48], video[:, k, 20:30, 30:40])  # whole, 8 px right
    assert torch.equal(last[:, 20:30, 30:38], bg[:, 20:30, 30:38])  # uncovered: the background
    dark = (last.mean(0) + 1) * 127.5 < cfg.hand_max_luma
    assert int(dark.sum()) == 100


def test_fill_behind_keeps_frame_k_where_nothing_earlier_shows_the_background():
    video, k, cfg = _scene(), 12, MotionConfig()
    hole = torch.zeros(64, 80, dtype=torch.bool)
    hole[20:30, 30:40] = True
    assert torch.equal(fill_behind(video, k, hole, cfg), video[:, k])


def test_blur_keeps_the_mean_and_skips_tiny_sigmas():
    frame = _texture()[None]
    assert blur_frames(frame, torch.tensor([0.1])) is frame
    out = blur_frames(frame, torch.tensor([2.0]))[0]
    assert out.shape == frame.shape[1:] and abs(float(out.mean() - frame.mean())) < 0.02
    assert float(out.std()) < float(frame.std())
    both = blur_frames(frame.repeat(2, 1, 1, 1), torch.tensor([0.1, 2.0]))  # per-frame sigma
    assert torch.equal(both[0], frame[0]) and torch.allclose(both[1], out, atol=1e-5)


def test_camera_fit_learns_a_predictable_drift():
    cfg = MotionConfig(horizon=6, camera_past=4)
    rng = np.random.default_rng(0)
    past, fut = [], []
    for _ in range(400):  # constant velocity per window: the future is linear in the past
        v = rng.normal(0, 1e-3)
        past.append(np.arange(-4, 0) * v)
        fut.append(np.arange(1, 7) * v)
    layer = MotionLayer(cfg, 4)
    fig = fit_camera(layer, np.asarray(past), np.asarray(fut))
    assert fig["mse"] < 0.01 * fig["mse_no_motion"]
    got = layer.camera(torch.tensor([[-4e-3, 4e-3], [-3e-3, 3e-3], [-2e-3, 2e-3], [-1e-3, 1e-3]]))
    assert torch.allclose(got[:, 0], torch.arange(1, 7) * 1e-3, atol=1e-4)
    assert torch.allclose(got[:, 1], -torch.arange(1, 7) * 1e-3, atol=1e-4)


def test_hand_head_fit_beats_no_motion_on_held_out_episodes():
    from dtwm_data.motion_features import HandStream, feature_size

    rng = np.random.default_rng(0)
    streams = []
    for _ in range(30):  # each hand drifts at its own constant speed: the track foretells it
        t = np.arange(120)[:, None, None]
        vel = rng.normal(0, 2e-3, (1, 2, 2))
        cen = 0.5 + vel * t
        joints = np.zeros((120, 2, 21, 3), np.float32)
        joints[..., 2] = 0.4
        streams.append(HandStream(cen.astype(np.float32), np.ones((120, 2), bool), joints,
                                  np.zeros((120, 2, 21, 21), np.float16)))
    cfg = MotionConfig(hidden=32)
    layer = MotionLayer(cfg, feature_size(cfg.history, cfg.touch))
    fig = fit_hand_head(layer, streams, steps=300, log=None)
    assert fig["heldout_mse"] < 0.2 * fig["heldout_mse_no_motion"]


def test_motion_layer_round_trip_and_a_predictor_that_uses_it(tmp_path):
    from dtwm_data.clip_window import window_from_clip
    from dtwm_data.motion_features import feature_size
    from dtwm_model.checkpoint import bundled_checkpoint
    from dtwm_model.predictor import Predictor
    from pipeline_factory import make_sample

    folder = tmp_path / "ckpt"
    shutil.copytree(bundled_checkpoint(), folder, ignore=shutil.ignore_patterns("motion.*"))
    plain = Predictor.from_checkpoint(folder)
    assert plain.motion_layer is None
    with pytest.raises(ValueError, match="no motion layer"):
        plain.configure(motion=True)
    cfg = MotionConfig()
    layer = MotionLayer(cfg, feature_size(cfg.history, cfg.touch))
    layer.hands.net[-1].bias.data[1::2] = 0.05  # every hand 5% of the width right
    layer.hands.spread_net[-1].bias.data.fill_(-20.0)  # and sure of it: the gate keeps the move
    layer.save(folder, {"figures": {}})
    assert has_motion(folder)
    again = MotionLayer.load(folder)
    assert torch.equal(again.hands.net[-1].bias, layer.hands.net[-1].bias)
    moving = Predictor.from_checkpoint(folder)
    assert moving.use_motion
    window = window_from_clip(make_sample(0))
    out = moving.predict(window)
    assert out.frames.shape == (keys.PREDICT_FRAMES, 96, 128, 3) and out.timings["motion"] >= 0
    off = moving.configure(motion=False).predict(window)
    assert np.array_equal(off.frames, plain.predict(window).frames)
    assert not np.array_equal(out.frames, off.frames)
    (folder / "motion.json").write_text("{")
    with pytest.raises(ValueError, match="motion.json"):
        MotionLayer.load(folder)


def test_config_errors_name_the_field():
    with pytest.raises(ValueError, match="MotionConfig.model_blend"):
        MotionConfig(model_blend=1.5)
    with pytest.raises(ValueError, match="MotionConfig.history"):
        MotionConfig(history=2)


def test_the_confidence_gate_shrinks_a_move_by_its_expected_error():
    with pytest.raises(ValueError, match="confidence_gate"):
        MotionConfig(spread=False, confidence_gate=1.0)  # a gate needs the spread head
    cfg = MotionConfig(hidden=16, spread=True, confidence_gate=2.0)
    head = MotionLayer(cfg, 8).hands
    x = torch.randn(3, 8)
    assert torch.equal(head.move(x), torch.zeros(3, cfg.horizon, 2))  # untrained: held
    head.net[-1].bias.data[1::2] = 0.05  # 5% of the width right at every frame
    for log_var, want in ((0.0, 0.05 ** 2 / (0.05 ** 2 + 2.0 * 2 * 0.01)), (-20.0, 1.0)):
        head.spread_net[-1].bias.data.fill_(log_var)
        assert torch.allclose(head.expected_error(x), torch.full((3, cfg.horizon), 2 * np.exp(log_var) * 0.01))
        assert torch.allclose(head.move(x), head(x) * want, atol=1e-7)
    ungated = MotionLayer(MotionConfig(hidden=16, spread=True), 8).hands
    ungated.load_state_dict(head.state_dict())
    assert torch.equal(ungated.move(x), head(x))


def test_the_spread_head_learns_which_hands_it_cannot_foresee(tmp_path):
    from dtwm_data.motion_features import HandStream, feature_size

    rng = np.random.default_rng(1)
    streams = []
    for _ in range(40):  # left hand: constant speed (foreseeable); right: a jittery random walk
        t = np.arange(120)[:, None]
        left = 0.5 + rng.normal(0, 2e-3, (1, 2)) * t
        right = 0.5 + np.cumsum(rng.normal(0, 6e-3, (120, 2)), 0)
        cen = np.stack([left, right], 1).astype(np.float32)
        joints = np.zeros((120, 2, 21, 3), np.float32)
        joints[..., 2] = 0.4
        streams.append(HandStream(cen, np.ones((120, 2), bool), joints, np.zeros((120, 2, 21, 21), np.float16)))
    cfg = MotionConfig(hidden=32, spread=True, confidence_gate=1.0)
    layer = MotionLayer(cfg, feature_size(cfg.history, cfg.touch))
    fig = fit_hand_head(layer, streams, steps=1000, log=None)
    assert fig["heldout_mse_surest_quarter"] < 0.2 * fig["heldout_mse_least_sure_quarter"]
    # a calibrated 2-D Gaussian puts 0.39 of the errors inside 1 sigma (seen: 0.28-0.35 on these
    # 4 held-out episodes); the untrained spread puts all of them inside, an overconfident none
    assert 0.1 < fig["heldout_inside_1sigma"] < 0.7
    layer.save(tmp_path, {"figures": fig})
    again = MotionLayer.load(tmp_path)
    x = torch.randn(4, layer.num_features)
    assert torch.equal(again.hands.move(x), layer.hands.move(x))


def test_a_motion_layer_written_before_the_spread_head_loads_without_it(tmp_path):
    import json

    layer = MotionLayer(MotionConfig(hidden=16, spread=False, confidence_gate=0.0), 8)
    layer.hands.net[-1].bias.data[1::2] = 0.05
    layer.save(tmp_path)
    doc = json.loads((tmp_path / "motion.json").read_text())
    for key in ("spread", "confidence_gate"):
        del doc["config"][key]
    (tmp_path / "motion.json").write_text(json.dumps(doc))
    old = MotionLayer.load(tmp_path)
    assert not old.cfg.spread and old.cfg.confidence_gate == 0.0 and old.hands.spread_net is None
    x = torch.randn(2, 8)
    assert torch.equal(old.hands.move(x), layer.hands(x))

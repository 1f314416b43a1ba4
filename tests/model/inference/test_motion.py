"""The motion layer: measurement, composition, fitting, the checkpoint file, the predictor."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
import torch

from dtwm_data import keys
from dtwm_model.inference.motion import (
    MotionConfig,
    MotionLayer,
    blur_frames,
    camera_forecast,
    dilate_masks,
    fill_behind,
    grey,
    hand_masks,
    has_motion,
    layered_frames,
    phase_shifts,
    repair_outliers,
    shift_frames,
)
from dtwm_model.training.motion_training import fit_camera, fit_hand_head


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
    video, k, cfg = _scene(), 12, MotionConfig(fill_unseen="frame_k")  # the layers before the field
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


def test_dilate_masks_grows_each_frame_by_a_square_and_stops_at_the_border():
    masks = torch.zeros(2, 9, 9, dtype=torch.bool)
    masks[0, 4, 4] = masks[1, 0, 0] = True
    out = dilate_masks(masks, 3)
    assert int(out[0].sum()) == 9 and bool(out[0, 3:6, 3:6].all())
    assert int(out[1].sum()) == 4 and bool(out[1, :2, :2].all())  # clipped, nothing wraps
    assert dilate_masks(masks, 1) is masks


def _windows(past: list, fut: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.asarray(past), np.asarray(fut), np.arange(len(past)) // 2  # two axes per window


def test_camera_fit_learns_a_predictable_drift():
    cfg = MotionConfig(horizon=6, camera_past=4, camera_context=0)
    rng = np.random.default_rng(0)
    past, fut = [], []
    for _ in range(400):  # constant velocity per window: the future is linear in the past
        v = rng.normal(0, 1e-3)
        past.append(np.arange(-4, 0) * v)
        fut.append(np.arange(1, 7) * v)
    layer = MotionLayer(cfg, 4)
    fig = fit_camera(layer, {4: _windows(past, fut)})["4"]
    assert fig["heldout_mse"] < 0.01 * fig["heldout_mse_no_motion"] and fig["heldout_windows"] > 0
    got, spread = layer.camera(torch.tensor([[-4e-3, 4e-3], [-3e-3, 3e-3], [-2e-3, 2e-3], [-1e-3, 1e-3]]))
    assert torch.allclose(got[:, 0], torch.arange(1, 7) * 1e-3, atol=1e-4)
    assert torch.allclose(got[:, 1], -torch.arange(1, 7) * 1e-3, atol=1e-4)
    assert spread.shape == (6, 2)


def _sway_windows(cfg: MotionConfig, n: int, seed: int) -> dict:
    """Windows of a smooth random sway (white noise under a 30-frame Gaussian, as the synthetic
    head's), rounded to whole pixels of a 480-row frame as the renderer does, per past length."""
    rng = np.random.default_rng(seed)
    lengths = (cfg.camera_past, cfg.camera_past + cfg.camera_context)
    out = {p: ([], [], []) for p in lengths}
    kernel = np.exp(-0.5 * (np.arange(-90, 91) / 30.0) ** 2)
    for e in range(n):
        sway = np.rint(5 * np.convolve(rng.standard_normal(400), kernel, "valid") / 7.0) / 480
        for k in range(lengths[1], len(sway) - cfg.horizon, 9):
            for p in lengths:
                past, fut, group = out[p]
                past.append(sway[k - p:k] - sway[k])
                fut.append(sway[k + 1:k + 1 + cfg.horizon] - sway[k])
                group.append(e)
    return {p: tuple(np.asarray(a) for a in r) for p, r in out.items()}


def test_a_longer_past_forecasts_a_smooth_sway_better():
    cfg = MotionConfig(camera_past=12, camera_context=36)
    layer = MotionLayer(cfg, 4)
    assert layer.camera.lengths == [12, 48]
    fig = fit_camera(layer, _sway_windows(cfg, 60, seed=3))
    short, long = (1 - fig[p]["heldout_mse"] / fig[p]["heldout_mse_no_motion"] for p in ("12", "48"))
    assert 0.2 < short < long  # the 12-frame map already helps; the long one removes more
    assert long > short + 0.05  # 0.11-0.30 seen over seeds 3-5


def test_a_lone_jump_in_the_measured_shifts_is_repaired_and_a_smooth_course_kept():
    ramp = torch.stack([torch.linspace(-0.012, -0.001, 12), torch.linspace(0.006, 0.0005, 12)], -1)
    assert torch.equal(repair_outliers(ramp, 12, 0.003), ramp)  # frame K (zero) follows the ramp
    jolt = ramp.clone()
    jolt[5, 1] = 0.025  # the correlation locked onto a hand for one frame
    fixed = repair_outliers(jolt, 12, 0.003)
    assert abs(float(fixed[5, 1]) - float(ramp[5, 1])) < 0.001
    assert torch.equal(fixed[torch.arange(12) != 5], ramp[torch.arange(12) != 5])
    assert torch.equal(repair_outliers(jolt, 12, 0.0), jolt)


def test_camera_forecast_falls_back_to_the_short_map_then_holds():
    cfg = MotionConfig(camera_past=3, camera_context=2, horizon=4, camera_repair=0.0)
    layer = MotionLayer(cfg, 4)
    layer.camera.maps(3)[0].fill_(1.0)
    layer.camera.maps(5)[0].fill_(2.0)
    calm = torch.full((5, 2), 0.001)
    assert torch.allclose(camera_forecast(layer, calm)[0], torch.full((4, 2), 0.010))  # the long map
    assert torch.allclose(camera_forecast(layer, calm[2:])[0], torch.full((4, 2), 0.003))  # too short
    jolt = calm.clone()
    jolt[0] = 0.5  # a failed measurement in the older frames only: the short map still forecasts
    assert torch.allclose(camera_forecast(layer, jolt)[0], torch.full((4, 2), 0.003))
    jolt[-1] = 0.5
    assert camera_forecast(layer, jolt) is None
    with pytest.raises(ValueError, match="reads 4 past shifts"):
        layer.camera(calm[:4])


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
    # 60 steps at lr 1e-2: held-out ratio 0.000-0.005 over seeds 0-4 (300 at 1e-3: 0.000-0.003;
    # untrained: 1.0)
    fig = fit_hand_head(layer, streams, steps=60, lr=1e-2, log=None)
    assert fig["heldout_mse"] < 0.2 * fig["heldout_mse_no_motion"]


def test_motion_layer_round_trip_and_a_predictor_that_uses_it(tmp_path):
    from pipeline_factory import make_sample

    from dtwm_data.clip_window import window_from_clip
    from dtwm_data.motion_features import feature_size
    from dtwm_model.checkpoint import bundled_checkpoint
    from dtwm_model.inference.predictor import Predictor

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
    # with any weights and standardisation, move standardises once and gives exactly the gate
    # applied to the public mean and expected error
    torch.manual_seed(0)
    for p in head.parameters():
        p.data.normal_(0, 0.5)
    head.mean.normal_(), head.std.uniform_(0.5, 2.0)
    mu, err = head(x), head.expected_error(x)
    m2 = (mu ** 2).sum(-1)
    assert torch.equal(head.move(x), mu * (m2 / (m2 + 2.0 * err).clamp_min(1e-12))[..., None])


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
    # 200 steps at lr 1e-2 learn what 1000 at 1e-3 did: over seeds 1-6 the quarter ratio is
    # 0.000-0.002 (1000 at 1e-3: 0.001-0.008; untrained: 1.0)
    fig = fit_hand_head(layer, streams, steps=200, lr=1e-2, log=None)
    assert fig["heldout_mse_surest_quarter"] < 0.2 * fig["heldout_mse_least_sure_quarter"]
    # a calibrated 2-D Gaussian puts 0.39 of the errors inside 1 sigma (seen: 0.23-0.46 over
    # seeds 1-6, 0.34 for this one, on 4 held-out episodes); the untrained spread puts nearly all
    # of them inside (0.93-1.0), an overconfident none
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


def test_the_inpaint_fill_leaves_no_ghost_where_no_background_was_ever_seen():
    video, k = _scene(), 12  # the hand sat at its place in every observed frame: never uncovered
    masks = hand_masks(video[:, k], torch.tensor([[0.39, 0.44], [0, 0]]), [True, False], MotionConfig())
    hands = torch.zeros(2, 36, 2)
    hands[0, :, 1] = 16 / 80  # 16 columns right: the old place is uncovered
    still = torch.zeros(36, 2), torch.zeros(36, 2)
    ghost = layered_frames(video, k, masks, hands, *still, MotionConfig(fill_unseen="frame_k"))[:, -1]
    clean = layered_frames(video, k, masks, hands, *still, MotionConfig())[:, -1]  # inpaint: new layers
    assert (ghost[:, 20:30, 30:40] == -0.9).all()  # frame K's hand stays where it was
    assert (clean[:, 20:30, 30:40] > -0.5).all()  # filled from the bright texture around it
    assert torch.equal(clean[:, 20:30, 46:56], ghost[:, 20:30, 46:56])  # the moved hand itself: the same
    hole = torch.zeros(64, 80, dtype=torch.bool)
    hole[20:30, 30:40] = True
    frame = video[:, k]
    filled = fill_behind(video, k, hole, MotionConfig(fill_unseen="inpaint"))
    assert torch.equal(filled[:, ~hole], frame[:, ~hole])  # only the hole changes
    with pytest.raises(ValueError, match="fill_unseen"):
        MotionConfig(fill_unseen="blur")

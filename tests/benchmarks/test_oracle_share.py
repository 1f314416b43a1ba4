"""benchmarks/oracle_share.py: the oracle moves frame K's pixels by the true moves, and the share
is the ratio of the two margins over the held frame."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from benchmarks import oracle_share as bench
from dtwm_data import keys


def test_the_share_is_the_ratio_of_the_mean_margins():
    held = np.zeros(40)
    oracle = np.full(40, 2.0)
    model = np.random.default_rng(0).normal(0.5, 0.1, 40)
    share, lo, hi = bench.ratio_ci(model, oracle, held)
    assert share == pytest.approx(model.mean() / 2.0)
    assert lo < share < hi and hi - lo < 0.1


def test_true_moves_hold_the_last_known_move(monkeypatch):
    import dtwm_data.motion_features as mf

    T, k = 20, 5
    cen = np.zeros((T, 2, 2), np.float32)
    cen[:, 0, 0] = np.arange(T) * 0.01  # the left hand moves down 0.01 a frame
    ok = np.ones((T, 2), bool)
    ok[8:10, 0] = False  # lost for two frames
    ok[k, 1] = False  # the right hand is not tracked at K: held
    monkeypatch.setattr(mf, "hand_tracks", lambda j, v: (cen, ok))
    sample = type("S", (), {"joints": np.zeros((T, 2, 21, 3)), "joints_valid": ok})()
    moves = bench.true_moves(sample, k, 6).numpy()
    np.testing.assert_allclose(moves[0, :, 0], [0.01, 0.02, 0.02, 0.02, 0.05, 0.06], atol=1e-6)
    assert not moves[1].any()


def test_true_camera_measures_the_shift_of_the_true_frames():
    import cv2

    from dtwm_model.checkpoint import bundled_checkpoint
    from dtwm_model.inference.motion import MotionLayer

    layer = MotionLayer.load(bundled_checkpoint())
    rng = np.random.default_rng(0)
    base = cv2.resize(rng.integers(0, 255, (60, 80, 3), dtype=np.uint8), (320, 240), interpolation=cv2.INTER_CUBIC)
    frames = np.stack([np.roll(base, (2 * i, -i), axis=(0, 1)) for i in range(5)])  # down 2, left 1 a frame
    shifts = bench.true_camera(layer, frames, 0, 4).numpy()
    np.testing.assert_allclose(shifts[:, 0] * 240, [2, 4, 6, 8], atol=0.3)
    np.testing.assert_allclose(shifts[:, 1] * 320, [-1, -2, -3, -4], atol=0.3)


def test_with_no_true_motion_the_oracle_is_the_held_frame(tmp_path, monkeypatch):
    from dtwm_data.clips import ClipStore, build_clip_cache
    from dtwm_data.synth import SynthConfig, synthesize_corpus
    from dtwm_model.inference.predictor import Predictor

    synthesize_corpus(tmp_path / "corpus", config=SynthConfig(episodes=1, seed=5, frames=(49, 49)))
    build_clip_cache(tmp_path / "corpus", tmp_path / "clips", progress=False)
    store = ClipStore(tmp_path / "clips")
    sample = store.load(store.clip_ids[0])
    predictor = Predictor.from_checkpoint(None)
    k = keys.OBSERVED_K
    hw = np.asarray(sample.video).shape[1:3]
    monkeypatch.setattr(bench, "true_moves", lambda s, k, n: torch.zeros(2, n, 2))
    monkeypatch.setattr(bench, "true_camera", lambda layer, f, k, n: torch.zeros(n, 2))
    still = bench.oracle_frames(predictor, sample, k, hw)
    held = np.repeat(np.asarray(sample.video)[k:k + 1], keys.PREDICT_FRAMES, axis=0)
    assert still.shape == held.shape
    assert np.abs(still.astype(int) - held).max() <= 1
    monkeypatch.setattr(bench, "true_camera", lambda layer, f, k, n: torch.full((n, 2), 0.02))
    moved = bench.oracle_frames(predictor, sample, k, hw)
    assert np.abs(moved.astype(int) - held).mean() > 1.0  # the background moved with the camera

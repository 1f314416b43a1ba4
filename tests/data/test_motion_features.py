"""Hand-motion features and training windows from a video-free synthetic corpus."""

from __future__ import annotations

import numpy as np
import pytest

from dtwm_data.episode import EpisodeError, find_episodes, read_episode
from dtwm_data.motion_features import corpus_streams, feature_size, hand_features, hand_windows
from dtwm_data.synth import SynthConfig, synthesize_corpus


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    root = tmp_path_factory.mktemp("novideo")
    synthesize_corpus(root, config=SynthConfig(episodes=3, seed=4, video=False, frames=(120, 160)))
    return root


def test_a_video_free_episode_is_read_only_when_asked(corpus):
    path = find_episodes(corpus)[0]
    with pytest.raises(EpisodeError, match="chest.mp4"):
        read_episode(path, check_video=False)
    ep = read_episode(path, check_video=False, require_video=False)
    assert ep.joints.shape[0] == ep.num_frames


@pytest.mark.parametrize("touch", [True, False])
def test_windows_have_the_declared_feature_size_and_true_displacements(corpus, touch):
    streams = corpus_streams(corpus)
    assert len(streams) == 3
    x, y, m = hand_windows(streams, 13, 36, touch, stride=10)
    assert x.shape[1] == feature_size(13, touch) and y.shape == (len(x), 36, 2) and m.shape == (len(x), 36)
    assert np.isfinite(x).all()
    s = streams[0]
    k = next(k for k in range(12, 60) if s.valid[k, 0] and s.valid[k + 5, 0])
    xs, ys, ms = hand_windows([s], 13, 36, touch, stride=1)
    first = [i for i in range(len(xs)) if np.array_equal(xs[i], hand_features(
        s.centroids, s.valid, s.joints, s.pressure, k, 0, 13, touch))]
    assert first and np.allclose(ys[first[0], 4], s.centroids[k + 5, 0] - s.centroids[k, 0])


def test_each_window_names_its_stream_frame_and_hand(corpus):
    streams = corpus_streams(corpus)
    x, y, m = hand_windows(streams, 13, 36, True, stride=10)
    xi, yi, mi, index = hand_windows(streams, 13, 36, True, stride=10, with_index=True)
    np.testing.assert_array_equal(x, xi)  # the same windows, in the same order
    assert index.shape == (len(x), 3)
    for row, (i, k, h) in enumerate(index[::7]):
        s = streams[i]
        np.testing.assert_array_equal(xi[row * 7], hand_features(
            s.centroids, s.valid, s.joints, s.pressure, k, h, 13, True, last=int(s.last[k, h])))


def test_features_need_the_history():
    with pytest.raises(ValueError, match="13 frames"):
        hand_features(np.zeros((20, 2, 2)), np.ones((20, 2), bool), np.zeros((20, 2, 21, 3)),
                      np.zeros((20, 2, 21, 21)), 5, 0, 13, True)


def test_training_windows_fill_joints_causally_as_the_node_does():
    """Issue #25: a window whose frame K falls in a detection gap has no hand (skipped), and a
    window's history counts a gap frame only once a detection at or before K closed the gap,
    exactly fill_until's (the node's) validity of that window."""
    from dtwm_data.joints import fill_gaps, fill_until
    from dtwm_data.motion_features import HandStream

    t, history = 60, 13
    rng = np.random.default_rng(0)
    joints = (np.cumsum(rng.normal(0, 0.01, (t, 2, 21, 3)), 0) + 0.5).astype(np.float32)
    detected = np.ones((t, 2), bool)
    detected[20:25, 0] = False
    filled, ok = fill_gaps(joints, detected)
    cen = rng.random((t, 2, 2)).astype(np.float32)
    whole = HandStream(cen, ok, filled, np.zeros((t, 2, 21, 21), np.float16))
    causal = HandStream(cen, ok, filled, np.zeros((t, 2, 21, 21), np.float16),
                        last=np.maximum.accumulate(np.where(detected, np.arange(t)[:, None], -1)))
    x_whole, _, _ = hand_windows([whole], history, 12, False, stride=1)
    x, _, _ = hand_windows([causal], history, 12, False, stride=1)
    assert len(x_whole) - len(x) == 5  # K = 20..24 of the left hand skipped
    for k in (25, 28, 32):  # K after the gap: the gap is closed, as fill_until fills it
        _, v = fill_until(joints, detected, k - history + 1, k)
        feats = hand_features(cen, ok, filled, whole.pressure, k, 0, history, False,
                              last=int(causal.last[k, 0]))
        np.testing.assert_array_equal(feats[2 * history:3 * history], v[:, 0].astype(np.float32))
    # a window ending at 19, just before the gap, is unchanged
    f19 = hand_features(cen, ok, filled, whole.pressure, 19, 0, history, False, last=19)
    np.testing.assert_array_equal(f19, hand_features(cen, ok, filled, whole.pressure, 19, 0,
                                                     history, False))

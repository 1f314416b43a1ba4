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


def test_features_need_the_history():
    with pytest.raises(ValueError, match="13 frames"):
        hand_features(np.zeros((20, 2, 2)), np.ones((20, 2), bool), np.zeros((20, 2, 21, 3)),
                      np.zeros((20, 2, 21, 21)), 5, 0, 13, True)

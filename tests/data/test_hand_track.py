import numpy as np

from dtwm_data.hand_track import track_hands


def _frames(path, n=6, h=48, w=64):
    frames = np.full((n, h, w, 3), 200, np.uint8)
    for i, (y, x) in enumerate(path):
        frames[i, y - 3:y + 3, x - 3:x + 3] = 10  # a dark glove blob
    return frames


def test_tracks_a_moving_dark_blob_from_its_start():
    path = [(20, 20 + 2 * i) for i in range(6)]
    frames = _frames(path)
    cent, vis = track_hands(frames, np.array([[20 / 48, 20 / 64], [0.5, 0.5]]),
                            np.array([True, False]))
    assert vis[:, 0].all() and not vis[:, 1].any()
    np.testing.assert_allclose(cent[:, 0, 0] * 48, [p[0] for p in path], atol=0.6)
    np.testing.assert_allclose(cent[:, 0, 1] * 64, [p[1] for p in path], atol=0.6)
    assert np.isnan(cent[:, 1]).all()


def test_hand_that_vanishes_is_not_visible_and_search_stays_put():
    frames = _frames([(20, 20)] * 2 + [(20, 20)] * 4)
    frames[2:4] = 200  # blob gone in frames 2-3
    cent, vis = track_hands(frames, np.array([[20 / 48, 20 / 64]] * 2), np.array([True, False]))
    assert vis[:, 0].tolist() == [True, True, False, False, True, True]
    assert np.isnan(cent[2:4, 0]).all()


def test_far_blob_outside_the_search_window_is_ignored():
    frames = _frames([(40, 60)] * 3)
    cent, vis = track_hands(frames, np.array([[5 / 48, 5 / 64]] * 2), np.array([True, False]),
                            crop_frac=0.2)
    assert not vis.any()


def test_channel_mean_of_uint8_is_the_float_mean_exactly():
    """The integer-sum grey image the tracker, the silhouettes and SSIM share gives the float
    mean's values bit for bit, in both precisions, for every channel sum 0..765."""
    from dtwm_data.hand_track import channel_mean

    sums = np.arange(766)
    frames = np.stack([np.minimum(sums, 255), np.clip(sums - 255, 0, 255), np.clip(sums - 510, 0, 255)],
                      axis=-1).astype(np.uint8)[None]  # (1, 766, 3): every sum once
    for dtype in (np.float32, np.float64):
        got = channel_mean(frames, dtype)
        assert got.dtype == dtype
        np.testing.assert_array_equal(got, frames.astype(dtype).mean(axis=-1))
    floats = frames.astype(np.float64) / 255.0  # non-uint8 frames: the plain mean
    np.testing.assert_array_equal(channel_mean(floats), floats.mean(axis=-1))

"""``dtwm_data.video_io``: the one mp4 reader / writer (RGB in, RGB out, errors name the file)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from dtwm_data.video_io import read_video, resize_frames, write_video


def test_round_trip_keeps_rgb_order_and_size(tmp_path):
    frames = np.zeros((5, 64, 80, 3), np.uint8)
    frames[..., 0] = 200  # red: a swapped channel order would read back blue
    frames[2:, :, :40, 1] = 150
    write_video(tmp_path / "v.mp4", frames)
    back = read_video(tmp_path / "v.mp4")
    assert back.shape == frames.shape and back.dtype == np.uint8
    assert abs(back[..., 0].mean() - 200) < 8 and back[..., 2].mean() < 8
    assert np.abs(back.astype(int) - frames).mean() < 6  # lossy, but the same picture


def test_an_iterator_needs_its_size_and_errors_name_the_file(tmp_path):
    gen = (np.full((32, 48, 3), i * 40, np.uint8) for i in range(3))
    write_video(tmp_path / "g.mp4", gen, hw=(32, 48))
    assert read_video(tmp_path / "g.mp4").shape == (3, 32, 48, 3)
    with pytest.raises(FileNotFoundError, match="nothere.mp4"):
        read_video(tmp_path / "nothere.mp4")
    (tmp_path / "junk.mp4").write_bytes(b"not a video at all")
    with pytest.raises(ValueError, match="junk.mp4"):
        read_video(tmp_path / "junk.mp4")
    with pytest.raises(ValueError, match="empty.mp4"):
        write_video(tmp_path / "empty.mp4", [])


def test_resize_frames_shrinks_by_area_and_keeps_a_match():
    frames = np.random.default_rng(0).integers(0, 255, (2, 40, 60, 3), dtype=np.uint8)
    assert resize_frames(frames, (40, 60)) is frames
    small = resize_frames(frames, (20, 30))
    assert small.shape == (2, 20, 30, 3)
    want = frames.reshape(2, 20, 2, 30, 2, 3).mean((2, 4))
    assert np.abs(small - want).max() <= 1  # INTER_AREA at an exact factor 2 is the block mean


def test_resize_frames_bilinear_both_ways_for_the_scoring():
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 256, size=(2, 384, 512, 3), dtype=np.uint8)
    out = resize_frames(frames, (320, 432), "bilinear")
    assert out.shape == (2, 320, 432, 3) and out.dtype == np.uint8
    np.testing.assert_array_equal(out[1], cv2.resize(frames[1], (432, 320), interpolation=cv2.INTER_LINEAR))
    assert resize_frames(out, (320, 432), "bilinear") is out


def test_resize_frames_names_an_unknown_interpolation():
    with pytest.raises(ValueError, match="interpolation 'cubic'"):
        resize_frames(np.zeros((1, 4, 4, 3), np.uint8), (2, 2), "cubic")

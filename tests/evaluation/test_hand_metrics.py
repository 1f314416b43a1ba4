"""Hand crops, the DTW against a brute-force search, and the behaviour metrics on known motions."""

from __future__ import annotations

import numpy as np
import pytest

from dtwm_eval import hand_metrics as hm
from dtwm_eval.config import HandMetricConfig


def _all_paths(n: int, m: int):
    """Every monotone warping path from (0, 0) to (n-1, m-1) with steps (1,0), (0,1), (1,1)."""
    def walk(i, j):
        if (i, j) == (n - 1, m - 1):
            yield [(i, j)]
            return
        for di, dj in ((1, 0), (0, 1), (1, 1)):
            if i + di < n and j + dj < m:
                for rest in walk(i + di, j + dj):
                    yield [(i, j)] + rest
    yield from walk(0, 0)


@pytest.mark.parametrize("n,m", [(1, 1), (1, 4), (3, 3), (4, 5), (6, 4)])
def test_dtw_matches_brute_force(n, m):
    rng = np.random.default_rng(n * 10 + m)
    for _ in range(3):
        a, b = rng.normal(0, 5, (n, 2)), rng.normal(0, 5, (m, 2))
        costs = []
        for path in _all_paths(n, m):
            costs.append((sum(np.linalg.norm(a[i] - b[j]) for i, j in path), len(path)))
        best = min(costs)
        total, steps = hm.dtw(a, b)
        assert total == pytest.approx(best[0], abs=1e-9)
        assert steps == best[1]
        assert hm.dtw_mean(a, b) == pytest.approx(best[0] / best[1])


def test_dtw_of_a_time_warped_copy_is_zero():
    a = np.cumsum(np.random.default_rng(0).normal(size=(10, 2)), axis=0)
    stretched = np.repeat(a, 2, axis=0)
    assert hm.dtw(a, stretched)[0] == pytest.approx(0.0)
    with pytest.raises(ValueError):
        hm.dtw(a[:0], a)


def test_skeleton_box_is_the_union_enlarged_by_a_quarter():
    render = np.zeros((3, 100, 200, 3), np.uint8)
    render[0, 40:50, 100:120, 0] = 255  # rows 40..49, cols 100..119
    render[2, 55:60, 90:95, 1] = 255  # union: rows 40..59, cols 90..119
    box = hm.skeleton_box(render, margin=0.25, min_pixels=8)
    assert box == (35, 65, 82, 128)  # +- 5 rows (25% of 20), +- 7.5 cols (25% of 30)
    assert hm.skeleton_box(np.zeros_like(render)) is None
    edge = np.zeros((1, 100, 200, 3), np.uint8)
    edge[0, 0:10, 0:10, 0] = 255
    assert hm.skeleton_box(edge) == (0, 13, 0, 13)  # clipped at the image border
    assert hm.crop_resize(render, box, 128).shape == (3, 128, 128, 3)


def _glove_clip(shift_px: float = 0.0, n: int = 8, hw=(96, 128)):
    """A textured frame with one dark disc moving right by 2 px per frame (+ a fixed shift)."""
    yy, xx = np.mgrid[: hw[0], : hw[1]]
    base = 150 + 40 * np.sin(xx / 5.0) * np.cos(yy / 7.0)
    frames, centres = [], []
    for t in range(n):
        cy, cx = 48.0, 40.0 + 2 * t
        img = base.copy()
        img[(yy - cy) ** 2 + (xx - cx - shift_px) ** 2 < 100] = 20.0
        frames.append(np.repeat(np.clip(img, 0, 255)[..., None], 3, axis=-1).astype(np.uint8))
        centres.append([(cy + 0.5) / hw[0], (cx + 0.5) / hw[1]])
    cen = np.zeros((n, 2, 2), np.float32)
    cen[:, 0] = centres
    valid = np.zeros((n, 2), bool)
    valid[:, 0] = True  # the right hand is absent
    return np.stack(frames), cen, valid


def test_identical_videos_score_perfectly():
    frames, cen, valid = _glove_clip()
    s = hm.hand_behaviour(frames, frames, cen, valid, HandMetricConfig(crop_size=48))
    assert s["hand_iou"] == pytest.approx(1.0)
    assert s["hand_centroid_px"] == pytest.approx(0.0)
    assert s["hand_area_ratio"] == pytest.approx(1.0)
    assert s["hand_dtw_px"] == pytest.approx(0.0)
    assert s["flow_dir"] == pytest.approx(1.0)
    assert s["flow_mag_ratio"] == pytest.approx(1.0)


def test_a_shifted_glove_shows_in_every_metric():
    frames, cen, valid = _glove_clip()
    shifted, _, _ = _glove_clip(shift_px=6.0)
    s = hm.hand_behaviour(shifted, frames, cen, valid, HandMetricConfig(crop_size=48))
    assert s["hand_centroid_px"] == pytest.approx(6.0, abs=0.5)
    assert 0.2 < s["hand_iou"] < 0.9
    assert s["hand_dtw_px"] <= s["hand_centroid_px"] + 1e-9  # warping can only reduce the cost
    still = np.repeat(frames[:1], len(frames), axis=0)  # a frozen prediction does not move
    frozen = hm.hand_behaviour(still, frames, cen, valid, HandMetricConfig(crop_size=48))
    assert frozen["flow_mag_ratio"] < 0.2


def test_hand_iou_alone_is_hand_behaviours():
    frames, cen, valid = _glove_clip()
    cfg = HandMetricConfig(crop_size=48)
    for shift in (0.0, 3.0, 9.0):
        shifted, _, _ = _glove_clip(shift_px=shift)
        behaviour = hm.hand_behaviour(shifted, frames, cen, valid, cfg)
        assert hm.hand_iou(shifted, frames, cen, valid, cfg) == behaviour["hand_iou"]
    assert np.isnan(hm.hand_iou(frames, frames, cen, np.zeros_like(valid), cfg))
    with pytest.raises(ValueError, match="disagree"):
        hm.hand_iou(frames[:-1], frames, cen, valid, cfg)


def test_no_ground_truth_hand_gives_nan():
    frames, cen, valid = _glove_clip()
    s = hm.hand_behaviour(frames, frames, cen, np.zeros_like(valid), HandMetricConfig(crop_size=48))
    assert all(np.isnan(v) for v in s.values())
    assert set(s) == set(hm.HAND_METRICS)


def test_centred_box_stays_inside_the_image():
    assert hm.centred_box((2.0, 3.0), 20, (50, 60)) == (0, 20, 0, 20)
    assert hm.centred_box((49.0, 59.0), 20, (50, 60)) == (30, 50, 40, 60)
    assert hm.centred_box((25.0, 30.0), 100, (50, 60)) == (0, 50, 0, 60)


def test_a_blurred_or_frozen_glove_loses_iou():
    from dtwm_eval.metrics import gaussian_blur_frames

    frames, cen, valid = _glove_clip(n=12)
    cfg = HandMetricConfig(crop_size=48)
    exact = hm.hand_behaviour(frames, frames, cen, valid, cfg)["hand_iou"]
    blurred = hm.hand_behaviour(gaussian_blur_frames(frames, 4.0), frames, cen, valid, cfg)["hand_iou"]
    still = np.repeat(frames[:1], len(frames), axis=0)
    frozen = hm.hand_behaviour(still, frames, cen, valid, cfg)["hand_iou"]
    assert exact == pytest.approx(1.0)
    assert blurred < 0.9 and frozen < 0.6

"""Metrics measured from the frame-K hand position: a frozen, blurred or mistimed forecast loses."""

from __future__ import annotations

import numpy as np
import pytest

from dtwm_eval import hand_tracks as ht
from dtwm_eval.config import TrackMetricConfig
from dtwm_eval.metrics import gaussian_blur_frames

HW = (96, 128)
X0, Y0 = 40.0, 48.0


def _frame(cx: float | None) -> np.ndarray:
    yy, xx = np.mgrid[: HW[0], : HW[1]]
    img = 150 + 40 * np.sin(xx / 5.0) * np.cos(yy / 7.0)
    if cx is not None:
        img[(yy - Y0) ** 2 + (xx - cx) ** 2 < 100] = 20.0
    return np.repeat(np.clip(img, 0, 255)[..., None], 3, axis=-1).astype(np.uint8)


def _clip(depart_at: int | None, n: int = 24) -> np.ndarray:
    """The window after K: the glove holds at X0, then retracts right by 4 px per frame."""
    xs = [X0 if depart_at is None or t < depart_at else X0 + 4 * (t - depart_at + 1) for t in range(n)]
    return np.stack([_frame(x) for x in xs])


START = np.array([[(Y0 + 0.5) / HW[0], (X0 + 0.5) / HW[1]], [np.nan, np.nan]])
VALID = np.array([True, False])


def test_the_exact_forecast_scores_perfectly():
    gt = _clip(depart_at=10)
    s = ht.track_scores(gt, gt, START, VALID)
    assert s == {"hand_track_px": pytest.approx(0.0), "release_timing_agree": 1.0,
                 "release_onset_err": 0.0}


def test_a_frozen_forecast_misses_the_retraction():
    gt = _clip(depart_at=10)
    frozen = np.repeat(_frame(X0)[None], len(gt), axis=0)
    s = ht.track_scores(frozen, gt, START, VALID)
    # the real hand is 16 px away at window frame 13 and departs at 14 (> 16 px from then on)
    assert ht.departure_onset(ht.held_track(gt, START, VALID, TrackMetricConfig())[:, 0],
                              START[0] * HW, TrackMetricConfig()) == 14
    assert s["release_timing_agree"] == 0.0
    assert s["release_onset_err"] == pytest.approx(24 - 14)
    assert s["hand_track_px"] > 10


def test_blurring_the_glove_away_scores_like_freezing_it():
    gt = _clip(depart_at=10)
    blurred = gaussian_blur_frames(gt, 10.0)  # no pixel of the glove stays below grey 64
    frozen = np.repeat(_frame(X0)[None], len(gt), axis=0)
    sb, sf = ht.track_scores(blurred, gt, START, VALID), ht.track_scores(frozen, gt, START, VALID)
    assert sb["release_timing_agree"] == 0.0
    assert sb["hand_track_px"] == pytest.approx(sf["hand_track_px"], abs=1.0)


def test_a_late_retraction_is_outside_the_tolerance_an_early_one_inside():
    gt = _clip(depart_at=10)
    late = ht.track_scores(_clip(depart_at=18), gt, START, VALID)
    assert late["release_timing_agree"] == 0.0 and late["release_onset_err"] == pytest.approx(8)
    near = ht.track_scores(_clip(depart_at=12), gt, START, VALID, TrackMetricConfig(onset_tolerance=2))
    assert near["release_timing_agree"] == 1.0 and near["release_onset_err"] == pytest.approx(2)


def test_a_hand_that_stays_agrees_with_a_forecast_that_keeps_it():
    gt = _clip(depart_at=None)
    s = ht.track_scores(gt.copy(), gt, START, VALID)
    assert s["release_timing_agree"] == 1.0
    moved = ht.track_scores(_clip(depart_at=5), gt, START, VALID)  # a spurious retraction
    assert moved["release_timing_agree"] == 0.0


def test_no_hand_at_frame_k_gives_nan_and_config_is_checked():
    gt = _clip(depart_at=10)
    s = ht.track_scores(gt, gt, START, np.array([False, False]))
    assert set(s) == set(ht.TRACK_METRICS) and all(np.isnan(v) for v in s.values())
    with pytest.raises(ValueError, match="depart_px"):
        TrackMetricConfig(depart_px=0)
    with pytest.raises(ValueError, match="differ"):
        ht.track_scores(gt[:3], gt, START, VALID)


def test_per_hand_scores_are_track_scores_with_only_that_hand():
    """Two gloves, the left departing and the right staying: one tracking per video gives each
    hand exactly what ``track_scores`` gives with only that hand valid (self-evaluation's path)."""
    left, right = _clip(depart_at=10), np.flip(_clip(depart_at=None), axis=2)
    gt = np.minimum(left, right)
    frozen = np.repeat(gt[:1], len(gt), axis=0)
    start = np.array([START[0], [START[0, 0], 1 - START[0, 1]]])
    per_hand = ht.hand_track_scores(frozen, gt, start, np.array([True, True]))
    assert set(per_hand) == {0, 1}
    for hand in (0, 1):
        only = np.array([hand == 0, hand == 1])
        assert per_hand[hand] == ht.track_scores(frozen, gt, start, only)
    assert per_hand[0]["release_timing_agree"] == 0.0 and per_hand[1]["release_timing_agree"] == 1.0
    both = ht.track_scores(frozen, gt, start, np.array([True, True]))
    assert both["hand_track_px"] == pytest.approx(np.mean([s["hand_track_px"] for s in per_hand.values()]))
    assert ht.hand_track_scores(gt, gt, START, np.array([False, False])) == {}

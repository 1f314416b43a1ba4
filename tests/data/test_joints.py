"""Joint validity and gap filling (paper, appendix "Dataset and preprocessing")."""

from __future__ import annotations

import numpy as np
import pytest

from dtwm_data import joints as J


def _hand(offset=0.0):
    rng = np.random.default_rng(0)
    j = rng.normal(0, 0.02, (21, 3))
    j[:, 2] += 0.5
    return j + offset


@pytest.mark.parametrize(
    "entry,why",
    [
        (None, "null"),
        (_hand()[:20].tolist(), "20 joints"),
        (_hand().reshape(-1).tolist(), "flat 63 values"),
        ([[0.1, 0.2, 0.3]] * 20 + [[0.1, 0.2]], "ragged"),
        ("not joints", "string"),
        ({"x": 1}, "dict"),
        (np.where(np.arange(63).reshape(21, 3) == 7, np.nan, _hand()).tolist(), "one NaN"),
        (np.full((21, 3), np.nan).tolist(), "NaN-filled"),
        (np.where(np.arange(63).reshape(21, 3) == 3, np.inf, _hand()).tolist(), "inf"),
        (np.zeros((21, 3)).tolist(), "all zero"),
        (np.where(np.arange(63).reshape(21, 3) == 5, 1000.5, _hand()).tolist(), "|v| > 1000"),
        (np.where(np.arange(63).reshape(21, 3) == 5, -1e6, _hand()).tolist(), "v < -1000"),
        (np.ones((21, 3), dtype=bool).tolist(), "booleans"),
    ],
)
def test_invalid_records(entry, why):
    assert J.joint_record(entry) is None, why


def test_valid_records():
    good = _hand()
    out = J.joint_record(good.tolist())
    assert out is not None and out.dtype == np.float32 and out.shape == (21, 3)
    np.testing.assert_allclose(out, good, rtol=1e-6)
    edge = good.copy()
    edge[0] = [1000.0, -1000.0, 0.0]  # |v| == 1000 and a zero are allowed
    assert J.joint_record(edge) is not None
    ints = np.ones((21, 3), dtype=int).tolist()
    assert J.joint_record(ints) is not None


def test_joints_valid_vectorised():
    arr = np.stack([_hand(), np.zeros((21, 3)), np.full((21, 3), 2000.0), _hand(0.1)])
    arr = arr.reshape(2, 2, 21, 3)
    np.testing.assert_array_equal(J.joints_valid(arr), [[True, False], [False, True]])
    with pytest.raises(ValueError, match=r"\(21, 3\)"):
        J.joints_valid(np.zeros((4, 3)))


def test_joint_rows_to_array():
    rows = [
        {"left_pos": _hand().tolist(), "right_pos": None},
        {"left_pos": np.full((21, 3), np.nan).tolist(), "right_pos": _hand(0.05).tolist()},
        {"right_pos": _hand().tolist()},  # left key missing
        "garbage row",
    ]
    joints, valid = J.joint_rows_to_array(rows)
    assert joints.shape == (4, 2, 21, 3) and joints.dtype == np.float32
    expect = [[True, False], [False, True], [False, True], [False, False]]
    np.testing.assert_array_equal(valid, expect)
    assert np.all(np.isnan(joints[~valid])) and np.all(np.isfinite(joints[valid]))
    np.testing.assert_allclose(joints[1, 1], _hand(0.05), rtol=1e-6)


# ------------------------------------------------------------------------------ gaps
def _line(t):
    """Joints moving linearly in time, so exact interpolation recovers the truth."""
    base = _hand()
    vel = np.linspace(-1, 1, 63).reshape(21, 3) * 0.01
    return base[None] + np.arange(t)[:, None, None] * vel[None]


@pytest.mark.parametrize("gap,filled", [(1, True), (30, True), (31, False)])
def test_interior_gap(gap, filled):
    t = gap + 4
    truth = _line(t)
    valid = np.ones(t, dtype=bool)
    valid[2:2 + gap] = False
    joints = np.where(valid[:, None, None], truth, 0.0)  # garbage in the gap must not leak
    out, out_valid = J.fill_gaps(joints, valid)
    assert out.dtype == np.float32
    np.testing.assert_allclose(out[valid], truth[valid], rtol=1e-6)
    if filled:
        assert out_valid.all()
        np.testing.assert_allclose(out[2:2 + gap], truth[2:2 + gap], rtol=1e-5, atol=1e-6)
    else:
        np.testing.assert_array_equal(out_valid, valid)
        assert np.all(np.isnan(out[2:2 + gap]))


def test_gaps_at_the_ends_stay_invalid():
    t = 12
    valid = np.zeros(t, dtype=bool)
    valid[3:6] = True
    valid[8] = True
    out, out_valid = J.fill_gaps(_line(t), valid)
    expect = np.zeros(t, dtype=bool)
    expect[3:9] = True  # interior gap 6..7 filled; 0..2 and 9..11 need a frame on both sides
    np.testing.assert_array_equal(out_valid, expect)
    assert np.all(np.isnan(out[:3])) and np.all(np.isnan(out[9:]))
    np.testing.assert_allclose(out[6:8], _line(t)[6:8], rtol=1e-5)


def test_fill_gaps_per_hand_and_max_gap():
    t = 10
    joints = np.stack([_line(t), _line(t) + 0.1], axis=1)  # (T, 2, 21, 3)
    valid = np.ones((t, 2), dtype=bool)
    valid[2:5, 0] = False  # left gap of 3
    valid[6, 1] = False  # right gap of 1
    out, out_valid = J.fill_gaps(joints, valid, max_gap=2)
    np.testing.assert_array_equal(out_valid[:, 0], valid[:, 0])
    assert out_valid[:, 1].all()
    np.testing.assert_allclose(out[6, 1], joints[6, 1], rtol=1e-5)
    all_out, _ = J.fill_gaps(joints, valid)
    np.testing.assert_allclose(all_out, joints, rtol=1e-5)


def test_fill_gaps_rejects_non_finite_valid_frames_and_bad_shapes():
    t = 5
    joints = _line(t)
    joints[2, 4, 1] = np.nan  # marked valid but not finite: treated as a gap and filled
    out, out_valid = J.fill_gaps(joints, np.ones(t, dtype=bool))
    assert out_valid.all() and np.all(np.isfinite(out))
    one_valid, v = J.fill_gaps(joints, np.eye(1, t, 0, dtype=bool)[0])
    assert v.sum() == 1 and np.all(np.isnan(one_valid[1:]))
    with pytest.raises(ValueError, match="agree"):
        J.fill_gaps(np.zeros((5, 21, 3)), np.ones(4, dtype=bool))



# ------------------------------------------------------------------ causal filling (#25)
def _stream(seed: int, t: int = 80):
    rng = np.random.default_rng(seed)
    joints = np.cumsum(rng.normal(0, 0.01, (t, 2, 21, 3)), axis=0) + 0.5
    valid = rng.random((t, 2)) > 0.35
    for h in range(2):  # a long run and a few short ones
        s = int(rng.integers(0, t - 20))
        valid[s:s + int(rng.integers(3, 12)), h] = False
    return joints.astype(np.float32), valid


def test_a_window_whose_frame_k_is_a_gap_is_filled_from_the_past_only():
    joints, valid = _stream(0, 40)
    valid[:, 0] = True
    valid[20:25, 0] = False  # frames 20..24 missing; 25 is detected again
    j, v = J.fill_until(joints, valid, 10, 22, max_gap=30)  # window 10..22 ends in the gap
    assert v[:10, 0].all() and not v[10:, 0].any() and np.isnan(j[10:, 0]).all()
    future = joints.copy()
    future[23:] += 1.0  # frames after K change: frames <= K must not
    j2, v2 = J.fill_until(future, valid, 10, 22, max_gap=30)
    np.testing.assert_array_equal(np.nan_to_num(j), np.nan_to_num(j2))
    np.testing.assert_array_equal(v, v2)
    # once the gap closes before K it is interpolated, as over the whole episode
    j3, v3 = J.fill_until(joints, valid, 10, 30, max_gap=30)
    whole, whole_v = J.fill_gaps(joints, valid, 30)
    assert v3[:, 0].all()
    np.testing.assert_allclose(j3[:, 0], whole[10:31, 0])


def test_fill_until_anchors_on_the_last_detection_before_the_window():
    joints, valid = _stream(1, 40)
    valid[:, 1] = True
    valid[5:15, 1] = False  # the window 10..20 starts inside a gap opened at frame 5
    j, v = J.fill_until(joints, valid, 10, 20, max_gap=30)
    assert v[:, 1].all()
    whole, _ = J.fill_gaps(joints, valid, 30)
    np.testing.assert_allclose(j[:, 1], whole[10:21, 1])
    j, v = J.fill_until(joints, valid, 10, 20, max_gap=3)  # gap longer than max_gap
    assert not v[:5, 1].any() and v[5:, 1].all()
    with pytest.raises(ValueError, match="start <= end"):
        J.fill_until(joints, valid, 12, 10)


@pytest.mark.parametrize("seed", [2, 3])
def test_one_whole_stream_fill_and_last_detection_give_every_windows_fill(seed):
    """The hand head's shortcut (motion_features) equals fill_until for every window end K."""
    joints, valid = _stream(seed)
    whole, whole_v = J.fill_gaps(joints, valid, 6)
    last = J.last_detection(valid)
    for end in range(13, len(valid)):
        j, v = J.fill_until(joints, valid, end - 12, end, max_gap=6)
        frames = np.arange(end - 12, end + 1)[:, None]
        expect = whole_v[end - 12:end + 1] & (frames <= last[end])
        np.testing.assert_array_equal(v, expect)
        np.testing.assert_allclose(j[v], whole[end - 12:end + 1][v], rtol=0, atol=1e-6)


def test_last_detection():
    det = np.array([False, True, False, False, True, False])
    np.testing.assert_array_equal(J.last_detection(det), [-1, 1, 1, 1, 4, 4])

"""The planner message (JointTrajectory on dtwm/prediction): round trip, stamps, errors."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from dtwm_data import keys
from dtwm_msg_adapters import contract as C
from dtwm_msg_adapters import prediction as pr
from dtwm_msg_adapters.types import MessageError, as_float64, stamp_to_ns

T_K = 1700000000.0 + 12 / 30


def _pred(n=keys.PREDICT_FRAMES, track=True, observed=True, **over):
    rng = np.random.default_rng(n)
    vis = rng.random((n, 2)) > 0.3
    kw = dict(stamp=T_K, period=1 / 29.97, release_probability=[0.8, 0.05],
              release_probability_chunk2=[0.9, np.nan], in_contact=[True, False],
              force=[14.0, 0.0], force_trend=[-0.4, 0.0], contact_area=[0.2, 0.0], num_frames=n,
              pressure_missing=[0, 13], joints_missing=[1, 2])
    if track:
        kw.update(visible=vis, centroids=rng.random((n, 2, 2)))
    if observed:
        kw.update(observed_visible=[True, False], observed_centroids=[[0.4, 0.3], [0.5, 0.5]])
    return pr.PlannerPrediction(**{**kw, **over})


def _assert_same(a: pr.PlannerPrediction, b: pr.PlannerPrediction):
    assert a.stamp == b.stamp and a.period == b.period and a.num_frames == b.num_frames
    assert a.frame_id == b.frame_id
    for name in ("release_probability", "release_probability_chunk2", "in_contact", "force",
                 "force_trend", "contact_area", "pressure_missing", "joints_missing",
                 "pressure_quality", "release_model_missing", "contact_known", "frame_offsets_ns", "visible",
                 "centroids", "observed_visible", "observed_centroids"):
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is not None:
            np.testing.assert_array_equal(x, y, err_msg=name)
    assert a.extra.keys() == b.extra.keys()


@pytest.mark.parametrize("track, observed", [(True, True), (True, False), (False, False)])
def test_round_trip(types, wire, track, observed):
    pred = _pred(track=track, observed=observed)
    msg = pr.prediction_to_msg(pred, types=types)
    assert list(msg.joint_names) == list(pr.CHANNELS)
    assert len(msg.points) == keys.PREDICT_FRAMES + 1
    for decoded in [msg, *wire(msg)]:
        _assert_same(pr.msg_to_prediction(decoded), pred)


def test_centroids_of_invisible_frames_are_nan(types):
    pred = _pred()
    assert np.isnan(pred.centroids[~pred.visible]).all()
    assert np.isfinite(pred.centroids[pred.visible]).all()
    assert np.isnan(pred.observed_centroids[1]).all()


def test_times_match_the_predicted_frame_stamps(types):
    pred = _pred()
    msg = pr.prediction_to_msg(pred, types=types)
    base = stamp_to_ns(msg.header.stamp)
    assert msg.header.frame_id == C.CAMERA_FRAME_ID
    times = [base + stamp_to_ns(p.time_from_start) for p in msg.points]
    assert times[0] == base
    expect = pr.predicted_frame_stamps_ns(T_K, pred.period)
    assert times[1:] == expect.tolist()
    assert expect[0] - base == round(1e9 / 29.97)
    assert expect[-1] - base == round(36 * 1e9 / 29.97)
    np.testing.assert_allclose(pred.frame_stamps, T_K + pred.period * np.arange(1, 37), atol=1e-6)


def test_point_zero_holds_the_scalars_and_series_elsewhere(types):
    msg = pr.prediction_to_msg(_pred(), types=types)
    col = {n: i for i, n in enumerate(msg.joint_names)}
    p0 = as_float64(msg.points[0].positions)
    p5 = as_float64(msg.points[5].positions)
    assert p0[col["left/release_probability"]] == pytest.approx(0.8)
    assert p0[col["left/in_contact"]] == 1.0 and p0[col["right/in_contact"]] == 0.0
    assert p0[col["period"]] == pytest.approx(1 / 29.97)
    assert np.isnan(p5[col["left/release_probability"]]) and np.isnan(p5[col["period"]])
    assert p5[col["left/visible"]] in (0.0, 1.0)
    assert all(len(p.velocities) == 0 and len(p.effort) == 0 for p in msg.points)


def test_other_horizons_and_extra_channels(types, wire):
    extra = {"left/tactile_scale": np.linspace(0, 1, 9)}
    pred = _pred(n=8, extra=extra)
    msg = pr.prediction_to_msg(pred, types=types)
    got = pr.msg_to_prediction(wire(msg)[1])
    assert got.num_frames == 8
    np.testing.assert_array_equal(got.extra["left/tactile_scale"], extra["left/tactile_scale"])


def test_releases_and_chunks():
    pred = _pred()
    rel = pred.releases(0.5)
    assert [(h, c) for h, c, *_ in rel] == [("left", 1), ("left", 2)]
    hand, chunk, p, first, last = rel[0]
    assert p == pytest.approx(0.8)
    assert first == pytest.approx(T_K + pred.period)
    assert last == pytest.approx(T_K + 16 * pred.period)
    assert pred.chunk_interval(2)[0] == pytest.approx(T_K + 17 * pred.period)
    assert _pred(n=10).releases(0.5) == [("left", 1, pytest.approx(0.8),
                                          *_pred(n=10).chunk_interval(1))]
    with pytest.raises(ValueError, match="no release chunk 2"):
        _pred(n=10).chunk_interval(2)


def test_validation():
    with pytest.raises(ValueError, match=r"release_probability must be in \[0, 1\]"):
        _pred(release_probability=[1.2, 0.0])
    with pytest.raises(ValueError, match="period must be > 0"):
        _pred(period=0.0)
    with pytest.raises(ValueError, match=r"centroids must have shape \(36, 2, 2\)"):
        _pred(centroids=np.zeros((35, 2, 2)))
    with pytest.raises(ValueError, match="visible and .centroids go together"):
        _pred(track=False, visible=np.ones((36, 2), bool))


def test_malformed_messages_name_the_field(types):
    msg = pr.prediction_to_msg(_pred(), types=types)
    names = list(msg.joint_names)
    bad = SimpleNamespace(header=msg.header, joint_names=names[1:], points=msg.points)
    with pytest.raises(MessageError, match=r"^JointTrajectory\.joint_names: missing 'period'"):
        pr.msg_to_prediction(bad)
    pts = list(msg.points)
    pts[3] = SimpleNamespace(positions=[0.0], time_from_start=pts[3].time_from_start)
    with pytest.raises(MessageError, match=r"points\[3\]\.positions: length 1 != len"):
        pr.msg_to_prediction(SimpleNamespace(header=msg.header, joint_names=names, points=pts))
    pts = list(msg.points)[1:]
    with pytest.raises(MessageError, match=r"points\[0\]\.time_from_start"):
        pr.msg_to_prediction(SimpleNamespace(header=msg.header, joint_names=names, points=pts))
    with pytest.raises(MessageError, match=r"JointTrajectory\.points: empty"):
        pr.msg_to_prediction(SimpleNamespace(header=msg.header, joint_names=names, points=[]))


def test_unknowns_are_finite_flagged_values_on_the_wire_and_nan_when_read(types):
    # right hand: contact unknown (no usable reading), release models missing, a dead glove
    pred = _pred(release_probability=[np.nan, 0.0], release_probability_chunk2=[0.3, np.nan],
                 in_contact=[True, False], force=[2.0, np.nan], force_trend=[0.1, np.nan],
                 contact_area=[0.1, np.nan], pressure_quality=[0, 5],
                 release_model_missing=[True, True])
    msg = pr.prediction_to_msg(pred, types=types)
    col = {n: i for i, n in enumerate(msg.joint_names)}
    p0 = as_float64(msg.points[0].positions)
    hand_channels = [c for c in msg.joint_names if c.startswith(("left/", "right/"))
                     and c.split("/")[1] in pr.HAND_SCALARS]
    assert np.isfinite([p0[col[c]] for c in hand_channels]).all()  # nothing NaN on point 0
    assert p0[col["left/release_probability"]] == pr.RELEASE_UNKNOWN == -1.0
    assert p0[col["right/release_probability_chunk2"]] == -1.0
    assert p0[col["right/contact_known"]] == 0 and p0[col["right/force"]] == 0.0
    assert p0[col["left/contact_known"]] == 1 and p0[col["left/force"]] == 2.0
    assert p0[col["right/pressure_quality"]] == 5 and p0[col["left/release_model_missing"]] == 1
    back = pr.msg_to_prediction(msg)
    _assert_same(back, pred)  # -1 and contact_known 0 read back as unknown (NaN)
    assert np.isnan(back.release_probability[0]) and np.isnan(back.force[1])
    assert back.releases(0.0) == [("left", 2, 0.3, *back.chunk_interval(2))]  # no -1 "release"


@pytest.mark.parametrize("where", ["force", "centroids", "extra"])
def test_a_defined_value_that_is_not_finite_is_refused_before_a_message_exists(types, where):
    pred = _pred()
    if where == "force":
        pred.force[0] = np.inf  # past the dataclass check: the assembled table is checked too
        match = r"left/force at point 0 is inf"
    elif where == "centroids":
        i = int(np.flatnonzero(pred.visible[:, 1])[0])
        pred.centroids[i, 1, 0] = np.nan  # visible, yet no position
        match = rf"right/centroid_y at point {i + 1} is nan"
    else:
        pred.extra = {"debug/x": np.r_[np.inf, np.zeros(pred.num_frames)]}
        match = r"debug/x at point 0 is inf"
    with pytest.raises(ValueError, match=match):
        pr.prediction_to_msg(pred, types=types)


def test_slip_warning_channels_round_trip_and_say_unknown_as_minus_one(types):
    from dtwm_msg_adapters.contact import WARNING_FIELDS, HandContact

    warn = dict(slip_p_05=[0.7, np.nan], slip_p_10=[0.8, np.nan], release_p_05=[0.75, 0.0],
                release_p_10=[0.9, 0.1], time_to_event_s=[0.35, np.nan])
    msg = pr.prediction_to_msg(_pred(**warn), types=types)
    col = {n: i for i, n in enumerate(msg.joint_names)}
    p0 = as_float64(msg.points[0].positions)
    assert p0[col["left/slip_p_0.5s"]] == 0.7 and p0[col["left/time_to_event_s"]] == 0.35
    assert p0[col["right/slip_p_1.0s"]] == -1.0 and p0[col["right/time_to_event_s"]] == -1.0
    assert np.isnan(as_float64(msg.points[1].positions)[col["left/slip_p_0.5s"]])  # point 0 only
    back = pr.msg_to_prediction(msg)
    for name, want in warn.items():
        np.testing.assert_array_equal(getattr(back, name), want, err_msg=name)
    assert back.contact("left").slip_p_05 == 0.7 and "left/slip_p_0.5s" not in back.extra
    with pytest.raises(ValueError, match=r"PlannerPrediction.slip_p_05 must be in \[0, 1.0\]"):
        _pred(slip_p_05=[1.5, 0.0])
    with pytest.raises(ValueError, match=r"HandContact.time_to_event_s \(left\) must be >= 0"):
        HandContact("left", True).with_warning([0.1, 0.2, 0.3, 0.4, -0.5])
    rec = HandContact("left", True).with_warning([0.1, 0.2, 0.3, 0.4, 0.5])
    assert [getattr(rec, f) for f in WARNING_FIELDS] == [0.1, 0.2, 0.3, 0.4, 0.5]

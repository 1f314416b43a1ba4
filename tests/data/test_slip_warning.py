"""The slip and release warning (dtwm_data.slip_warning, dtwm_data.slip_fit): events, features
on series whose answers are known, the head-to-output step, the JSON document and the fit."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dtwm_data import slip_fit as fit
from dtwm_data import slip_warning as sw
from dtwm_data.synth_events import ContactDynamics, episode_events, simulate_events


# ------------------------------------------------------------------------------ events
def test_events_of_reads_every_let_go_and_its_cause_from_the_recorded_events():
    rng = np.random.default_rng(4)
    ev = simulate_events(rng, 900, ContactDynamics())
    other = simulate_events(np.random.default_rng(5), 900, ContactDynamics())
    records = episode_events({"left": ev, "right": other})
    got = sw.events_of(records, "left")
    want = [(c.release, c.outcome == "slip", c.course_start) for c in ev.cycles if c.release is not None]
    assert [(e.frame, e.slip, e.course_start) for e in got] == want and len(got) >= 2
    assert len(sw.events_of(records, "right")) == sum(c.release is not None for c in other.cycles)
    # the hand holds right up to the let-go and not on it; its force course came first
    assert all(ev.phase[e.frame - 1] == 2 and ev.phase[e.frame] == 3 for e in got)
    assert all(e.course_start < e.frame for e in got)
    with pytest.raises(ValueError, match="kind"):
        sw.events_of([{**records[0], "kind": "drop"}], "left")


def test_events_from_contact_ignore_flicker_and_know_no_cause():
    c = np.zeros(40, bool)
    c[5:15] = True   # let-go at 15
    c[20:30] = True
    c[31:40] = True  # a one-frame gap at 30: flicker, not a release
    got = sw.events_from_contact(c, min_off=3)
    assert [(e.frame, e.slip) for e in got] == [(15, None)]


def test_next_event_frames():
    events = [sw.HandEvent(10, False), sw.HandEvent(30, True)]
    frames = np.array([0, 10, 12, 30, 31])
    assert sw.next_event_frames(events, frames, False).tolist() == [10, 20, 18, np.inf, np.inf]
    assert sw.next_event_frames(events, frames, True).tolist() == [30, 20, 18, np.inf, np.inf]
    assert np.isnan(sw.next_event_frames([sw.HandEvent(5, None)], frames, True)).all()


# ---------------------------------------------------------------------------- features
def _named(values, names):
    return dict(zip(names, values))


def test_touch_features_of_a_steady_and_a_decaying_grip():
    n = 13
    area = np.full(n, 0.2)
    contact = np.ones(n, bool)
    steady = _named(sw.touch_features(np.full(n, 10.0), area, contact), sw.TOUCH_NAMES)
    assert steady["in_contact"] == 1 and steady["contact_run"] == 1.0
    assert steady["force_vs_peak"] == pytest.approx(10 / 10.05)
    assert steady["log_slope"] == pytest.approx(0, abs=1e-12)
    assert steady["log_ratio_12"] == pytest.approx(0, abs=1e-12) and steady["trend"] == 0
    f = 1000.0 * np.exp(-0.04 * np.arange(n))  # a slipping grip: log-rate -0.04 per frame
    decay = _named(sw.touch_features(f, area, contact), sw.TOUCH_NAMES)
    assert decay["log_slope"] == pytest.approx(-0.04, rel=1e-3)
    assert decay["log_curvature"] == pytest.approx(0, abs=1e-5)
    assert decay["log_ratio_4"] == pytest.approx(-0.16, rel=1e-3)
    assert decay["trend"] < 0 and decay["abs_trend"] == -decay["trend"]
    contact[:9] = False  # touched 4 frames ago
    assert _named(sw.touch_features(f, area, contact), sw.TOUCH_NAMES)["contact_run"] == 4 / 13
    with pytest.raises(ValueError, match="touch_features needs matching"):
        sw.touch_features(f[:12], area[:12], contact[:12])


def _hand(n=13, step=(0.01, 0.0, 0.0)):
    """A hand moving at a constant velocity, fingers at fixed offsets from the wrist."""
    offsets = np.zeros((21, 3))
    offsets[list(sw.KNUCKLES)] = [0.05, 0.0, 0.0]
    offsets[list(sw.FINGERTIPS)] = [0.1, 0.0, 0.0]
    path = np.arange(n)[:, None] * np.asarray(step)  # (n, 3)
    return (path[:, None, :] + offsets[None] + [0.0, 0.0, 0.5]).astype(np.float64)


def test_vision_features_of_a_hand_moving_steadily():
    joints, valid = _hand(), np.ones(13, bool)
    v = _named(sw.vision_features(joints, valid), sw.VISION_NAMES)
    assert v["vx"] == pytest.approx(0.01) and v["vy"] == pytest.approx(0.0)
    assert v["ax"] == pytest.approx(0.0, abs=1e-12) and v["speed_8"] == pytest.approx(0.01)
    assert v["closure"] == pytest.approx(2.0) and v["detected"] == 1
    valid[-2:] = False  # lost for the last two frames: the last detection is carried forward
    joints[-2:] = np.nan
    v2 = _named(sw.vision_features(joints, valid), sw.VISION_NAMES)
    assert v2["detected"] == 0 and v2["x"] == pytest.approx(v["x"] - 0.02)
    none = sw.vision_features(np.full((13, 21, 3), np.nan), np.zeros(13, bool))
    assert (none == 0).all()


# ----------------------------------------------------------------------------- outputs
def test_warning_values_make_the_heads_consistent_and_time_the_event():
    p = np.zeros((2, len(sw.HEADS)))
    rel = [sw.HEADS.index(f"release_{h}") for h in sw.RELEASE_HORIZONS_S]
    p[0, rel] = [0.8, 0.6, 0.9, 0.9, 0.9, 0.9]  # not monotone: 0.5 s is lifted to 0.8
    p[0, sw.HEADS.index("slip_0.5")] = 0.95  # above the release: capped (a slip is a let-go)
    out = sw.warning_values(p)
    col = {name: i for i, name in enumerate(sw.OUTPUTS)}
    assert out[0, col["release_p_0.5s"]] == 0.8 and out[0, col["slip_p_0.5s"]] == 0.8
    # mass 0.8 in (0, 0.25], 0.1 in (0.5, 0.75]: mean given a let-go within 2 s
    assert out[0, col["time_to_event_s"]] == pytest.approx((0.8 * 0.125 + 0.1 * 0.625) / 0.9)
    assert np.isnan(out[1, col["time_to_event_s"]])  # nothing expected at all
    rule = sw.contact_rule(np.array([True, False]))
    assert rule[:, :4].tolist() == [[1, 1, 1, 1], [0, 0, 0, 0]] and np.isnan(rule[:, 4]).all()


@pytest.fixture(scope="module")
def small_fit():
    samples = fit.synthetic_samples(episodes=12, seed=2, stride=6)
    return samples, fit.fit_warning(samples, sw.TOUCH, fit.FitConfig(hidden=8, max_iter=30))


def test_fit_learns_on_fitted_episodes_and_reports_on_held_out_ones(small_fit):
    samples, model = small_fit
    m = model.metrics
    held = fit.heldout_rows(samples, 5)
    assert m["n_heldout"] == held.sum() and m["n_fitted"] == (~held).sum() > 0
    assert set(m["heldout_auc"]) == set(sw.HEADS)
    assert set(model.thresholds) == set(sw.OUTPUTS[:4])
    y = samples.targets()
    assert ((y[:, sw.HEADS.index("slip_0.5")] <= y[:, sw.HEADS.index("release_0.5")])).all()
    out = model.warn(samples.touch, samples.vision)
    assert ((out[:, :4] >= 0) & (out[:, :4] <= 1)).all()


def test_document_round_trip_and_errors_name_the_file(small_fit, tmp_path):
    _, model = small_fit
    path = model.save(tmp_path / sw.WARNING_FILES[sw.TOUCH])
    back, err = sw.load_slip_warning(tmp_path)
    assert err is None and back.thresholds == model.thresholds
    x = np.random.default_rng(0).normal(size=(5, len(model.feature_names)))
    np.testing.assert_allclose(back.head_proba(x), model.head_proba(x))
    doc = json.loads(path.read_text())
    doc["weights"][0][0][0] = float("nan")
    path.write_text(json.dumps(doc))
    assert sw.load_slip_warning(tmp_path)[0] is None
    assert "weights[0] must be" in sw.load_slip_warning(tmp_path)[1]
    none, err = sw.load_slip_warning(tmp_path, sw.VISION)
    assert none is None and "slip_warning_vision.json" in err and "not found" in err


def test_window_warning_is_unknown_without_a_model_and_bounded_with_the_bundled_one():
    from dtwm_model.checkpoint import bundled_checkpoint

    pressure = np.zeros((13, 2, 21, 21), np.float32)
    joints = np.stack([_hand(), _hand()], 1)
    valid = np.ones((13, 2), bool)
    assert np.isnan(sw.window_warning(None, pressure, joints, valid)).all()
    model, err = sw.load_slip_warning(bundled_checkpoint())
    assert err is None, err
    out = sw.window_warning(model, pressure, joints, valid)
    assert out.shape == (2, 5) and ((out[:, :4] >= 0) & (out[:, :4] <= 1)).all()
    missing = np.zeros((13, 2), bool)
    missing[-1, 1] = True  # the right glove's last reading never came: its zeros are no let-go
    out = sw.window_warning(model, pressure, joints, valid, missing)
    assert np.isfinite(out[0, :4]).all() and np.isnan(out[1]).all()


def test_operating_threshold_is_the_lowest_reaching_the_precision():
    scores = np.array([0.9, 0.8, 0.7, 0.6, 0.5, 0.4])
    labels = np.array([1, 1, 0, 1, 0, 0])
    t, at = fit.operating_threshold(scores, labels, 0.75)
    assert t == 0.6 and at["precision"] == 0.75 and at["recall"] == 1.0
    t, at = fit.operating_threshold(scores, labels, 0.99)
    assert t == 0.8 and at["precision"] == 1.0
    noisy = np.array([0, 1, 1, 0, 1, 0])  # precision never reaches 0.9: the best F1 instead
    t, at = fit.operating_threshold(scores, noisy, 0.9)
    assert t == 0.5 and at["recall"] == 1.0 and at["rule"].startswith("best F1")


def test_precision_lower_bound_is_wilson_and_the_point_at_half_confidence():
    # Wilson, one-sided 95%: 20 of 20 -> 20 / (20 + 1.645^2) = 0.881; 10 of 10 -> 0.787
    low = fit.precision_lower_bound(np.array([20, 10, 16]), np.array([20, 10, 20]), 0.95)
    assert low[0] == pytest.approx(20 / (20 + 1.6448536**2)) and low[1] == pytest.approx(0.7871, abs=1e-4)
    assert low[2] < 0.8  # 16 of 20: point precision 0.8, its lower bound far below
    assert fit.precision_lower_bound(np.array([16]), np.array([20]), 0.5)[0] == pytest.approx(0.8)


def test_operating_threshold_guarantees_the_precision_bound_and_the_lead():
    # 20 true alarms, then false ones: the point precision reaches 0.8 at the 25th score (the
    # old rule's pick) but its 95% lower bound only down to the 21st (20 of 21: 0.812; 20 of
    # 22: 0.759).
    scores = np.linspace(1.0, 0.01, 100)
    labels = np.r_[np.ones(20), np.zeros(80)]
    t, at = fit.operating_threshold(scores, labels, 0.8, 0.5)
    assert t == scores[24] and at["precision"] == 0.8
    t, at = fit.operating_threshold(scores, labels, 0.8, 0.95)
    assert t == scores[20] and at["precision"] == pytest.approx(20 / 21)
    assert at["precision_lower"] == pytest.approx(0.8122, abs=1e-4)
    # 45 true alarms, one per event: 20 foreseen 0.4 s ahead, then 25 only 0.1 s ahead. The
    # bound holds down to the 50th (45 of 50: 0.808; of 51: 0.788); the median lead stays
    # >= 0.2 s only down to the 40th (20 + 20), the false alarms below it not counting.
    labels = np.r_[np.ones(45), np.zeros(55)]
    leads = (np.arange(100), np.r_[np.full(20, 0.4), np.full(25, 0.1), np.full(55, np.nan)])
    t, at = fit.operating_threshold(scores, labels, 0.8, 0.95)
    assert t == scores[49] and at["alarms"] == 50
    t, at = fit.operating_threshold(scores, labels, 0.8, 0.95, leads, 0.2)
    assert t == scores[39] and at["median_lead_s"] == pytest.approx(0.25) and at["alarms"] == 40
    # an event with several true alarms counts once, at its earliest (the largest time to it)
    assert fit.median_lead_s(np.array([0, 0, 1]), np.array([0.1, 0.4, 0.2])) == pytest.approx(0.3)
    # never reachable: the best F1, said so
    t, at = fit.operating_threshold(scores, labels, 0.8, 0.95, leads, 1.0)
    assert at["rule"].startswith("best F1") and t == scores[44] and at["recall"] == 1.0


def test_heldout_leads_name_each_event_once_per_hand():
    s = fit.WarningSamples(np.zeros((4, 16)), np.zeros((4, 16)), np.ones(4, bool),
                           to_release=np.array([6.0, 3.0, np.inf, 3.0]), to_slip=np.array([6.0, 3.0, np.inf, 3.0]),
                           episode=np.array([1, 1, 1, 1], dtype=object), frame=np.array([12, 15, 12, 15]),
                           hand=np.array([0, 0, 1, 1]))
    ids, secs = fit.heldout_leads(s, sw.SLIP, fps=30.0)
    assert ids[0] == ids[1] != ids[3] and ids[2] == -1
    np.testing.assert_allclose(secs, [0.2, 0.1, np.nan, 0.1])


def test_fit_config_checks_the_threshold_rule():
    with pytest.raises(ValueError, match="confidence"):
        fit.FitConfig(confidence=0.3)
    with pytest.raises(ValueError, match="min_lead_s"):
        fit.FitConfig(min_lead_s=-1.0)


def test_episode_bootstrap_bound_matches_wilson_when_every_alarm_is_its_own_episode():
    # 340 true alarms of 400, each from another episode: the clusters are the alarms, so the
    # bootstrap's 5th percentile is the binomial one, near Wilson's bound (0.818).
    labels = np.r_[np.ones(340), np.zeros(60)][np.random.default_rng(1).permutation(400)]
    low = fit.episode_bootstrap_lower(labels, np.arange(400), 0.95, n_boot=2000, seed=3)
    wilson = fit.precision_lower_bound(np.array([340]), np.array([400]), 0.95)[0]
    assert abs(low[-1] - wilson) < 0.01 and low[-1] < 0.85
    np.testing.assert_array_equal(low, fit.episode_bootstrap_lower(labels, np.arange(400), 0.95, 2000, 3))


def test_episode_bootstrap_threshold_sees_false_alarms_clustered_in_one_episode():
    # 9 episodes with 100 true alarms each (scores 1 .. 0.2); a tenth whose 150 false alarms
    # score 0.5 .. 0.1. Counted as independent alarms, all 1,050 reach the bar (900 of 1,050:
    # 0.857, Wilson bound 0.839), so Wilson's rule takes the lowest score. Resampling episodes,
    # the one bad episode drawn twice (a quarter of the draws) drags the precision to 0.73:
    # the bootstrap's rule stops higher, where few of its false alarms are above it.
    scores = np.r_[np.linspace(1.0, 0.2, 900), np.linspace(0.5, 0.1, 150)]
    labels = np.r_[np.ones(900), np.zeros(150)]
    episodes = np.r_[np.repeat(np.arange(9), 100)[np.random.default_rng(0).permutation(900)], np.full(150, 9)]
    t_wilson, at_wilson = fit.operating_threshold(scores, labels, 0.8, 0.95)
    assert t_wilson == pytest.approx(0.1) and at_wilson["precision_lower"] > 0.8
    t, at = fit.operating_threshold(scores, labels, 0.8, 0.95, clusters=episodes, n_boot=500)
    assert t > 0.3 and at["precision_lower"] >= 0.8 and "bootstrap" in at["rule"]
    below = scores >= t
    assert at["alarms"] == below.sum() and at["precision"] == pytest.approx(labels[below].mean())
    # at Wilson's pick, the bootstrap's bound is far below the bar
    low = fit.episode_bootstrap_lower(labels[np.argsort(-scores, kind="stable")],
                                      episodes[np.argsort(-scores, kind="stable")], 0.95, 500)
    assert low[-1] < 0.75


def test_fit_config_checks_the_bound():
    assert fit.FitConfig().bound == "episode_bootstrap"
    with pytest.raises(ValueError, match="bound"):
        fit.FitConfig(bound="normal")
    with pytest.raises(ValueError, match="n_boot"):
        fit.FitConfig(n_boot=10)


def test_run_shaped_bootstrap_bounds_the_precision_of_a_smaller_sparser_run():
    # 60 episodes of 50 windows (every 3rd frame, 5 s), 85% true alarms. A run of 20 s of
    # episodes keeping one window in five (a 0.5 s prediction period) holds 4 episodes' 10
    # windows each: its precision spreads far more than the whole held-out set's.
    rng = np.random.default_rng(2)
    episodes, frames = np.repeat(np.arange(60), 50), np.tile(12 + 3 * np.arange(50), 60)
    labels = (rng.random(3000) < 0.85) * 1.0
    whole = fit.episode_bootstrap_lower(labels, episodes, 0.95, 500)[-1]
    run = fit.episode_bootstrap_lower(labels, episodes, 0.95, 500, 0, frames, fit.RunShape(20.0, 15))[-1]
    assert 0.82 < whole < 0.85 and run < whole - 0.05
    with pytest.raises(ValueError, match="frames"):
        fit.episode_bootstrap_lower(labels, episodes, 0.95, 200, shape=fit.RunShape(20.0, 15))
    assert fit.FitConfig().run_shape() == fit.RunShape(180.0, 15)
    with pytest.raises(ValueError, match="run_s"):
        fit.FitConfig(run_s=-1.0)

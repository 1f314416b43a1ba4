"""benchmarks/slip_warning.py: its scoring on a tiny corpus with known events, where every
right answer is known in advance (AUC 1 for a perfect detector, ~0.5 for noise, exact lead
times, counted false alarms), and the offline rows of a small synthetic corpus."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks import slip_warning as bench
from dtwm_data.slip_warning import OUTPUTS, TOUCH, VISION

STEP, SPAN = 0.1, 60.0  # warnings every 0.1 s per hand, 60 s per episode
EVENTS_T = (10.0, 30.0)  # left hand: a slip at 10 s, a place at 30 s; right hand: none
EPISODES = 4
ALL_AT = {name: 0.5 for name in OUTPUTS[:4]}


def _corpus(score_fn, rng):
    """Warnings of EPISODES episodes; ``score_fn(t, hand, rng) -> (n, 5)`` is the touch detector."""
    t = np.round(np.arange(0.0, SPAN, STEP), 6)
    parts, events = [], {}
    for ep in range(EPISODES):
        for hand in (0, 1):
            n = len(t)
            parts.append(bench.Warnings(
                np.full(n, ep, dtype=object), np.full(n, hand), t.copy(), np.ones(n, bool),
                {TOUCH: score_fn(t, hand, rng), VISION: rng.uniform(size=(n, 5)),
                 "contact_bit": np.ones((n, 5))}))
        events[(ep, 0)] = [(EVENTS_T[0], True), (EVENTS_T[1], False)]
        events[(ep, 1)] = []
    return bench._concat(parts), events


def _perfect(lead_s: float, false_runs=()):
    """Scores 1 from ``lead_s`` before each event (per kind and horizon column), 0 elsewhere,
    plus alarm runs ``[(start, stop), ...]`` with no event near them."""
    def fn(t, hand, rng):
        out = np.zeros((len(t), 5))
        if hand == 0:
            for c, name in enumerate(OUTPUTS[:4]):
                kind = name.split("_")[0]
                for te, slip in zip(EVENTS_T, (True, False)):
                    if kind == "release" or slip:
                        out[(t >= te - lead_s - 1e-9) & (t < te), c] = 1.0
                for a, b in false_runs:
                    out[(t >= a - 1e-9) & (t <= b + 1e-9), c] = 1.0
        return out
    return fn


def _score(w, events, n_boot=50):
    return bench.score_warnings(w, events, {TOUCH: ALL_AT, VISION: ALL_AT}, n_boot=n_boot)


def test_labels_follow_the_events_horizon():
    w, events = _corpus(_perfect(0.5), np.random.default_rng(0))
    left = (w.episode == 0) & (w.hand == 0)
    y = bench.event_labels(w, events, "slip", 0.5)[left]
    t = w.t[left]
    assert set(np.round(t[y == 1], 6)) == set(np.round(np.arange(9.5, 10.0, 0.1), 6))  # 9.5..9.9
    y_rel = bench.event_labels(w, events, "release", 1.0)[left]
    assert y_rel.sum() == 20  # 10 warnings before each of the two let-gos
    unknown = {k: [(te, None) for te, _ in v] for k, v in events.items()}
    y_unknown = bench.event_labels(w, unknown, "slip", 0.5)
    assert np.isnan(y_unknown[w.hand == 0]).all()  # EgoTouch: a let-go's cause is not known
    assert (y_unknown[w.hand == 1] == 0).all()  # a hand that never lets go never slips


def test_a_perfect_detector_scores_auc_1_and_exact_lead_times():
    w, events = _corpus(_perfect(0.5), np.random.default_rng(1))
    figs = _score(w, events)
    for kind in ("slip", "release"):
        c = figs[kind]["0.5"][TOUCH]
        assert c["auc"] == 1.0 and c["precision"] == 1.0 and c["recall"] == 1.0
        assert c["median_lead_s"] == pytest.approx(0.5) and c["detected"] == 1.0
        assert c["false_alarms_per_min"] == 0.0
        assert c["events"] == EPISODES * (1 if kind == "slip" else 2)
    late = _score(*_corpus(_perfect(0.2), np.random.default_rng(2)))
    assert late["release"]["0.5"][TOUCH]["median_lead_s"] == pytest.approx(0.2)
    assert late["release"]["0.5"][TOUCH]["recall"] == pytest.approx(2 / 5)  # 9.8, 9.9 of 9.5..9.9
    assert late["release"]["0.5"][TOUCH]["precision"] == 1.0


def test_noise_scores_auc_near_half_and_the_contact_bit_exactly_half():
    w, events = _corpus(_perfect(0.5), np.random.default_rng(3))
    figs = _score(w, events, n_boot=200)
    c = figs["release"]["0.5"]
    # uniform noise: 40 positives give the AUC a standard error of ~0.045
    assert abs(c[VISION]["auc"] - 0.5) < 0.15
    assert c["contact_bit"]["auc"] == 0.5  # every hand in contact: the bit ranks nothing
    d = c[f"{TOUCH}_minus_{VISION}"]
    assert d["auc"] == pytest.approx(1.0 - c[VISION]["auc"])  # paired: same warnings
    assert 0 < d["auc_ci"][0] <= d["auc"] <= d["auc_ci"][1] <= 1.0


def test_false_alarms_are_counted_per_run_per_minute():
    runs = [(20.0, 20.3), (45.0, 45.0)]  # two runs with no event near: 4 warnings and 1
    w, events = _corpus(_perfect(0.5, runs), np.random.default_rng(4))
    figs = _score(w, events)
    c = figs["release"]["0.5"][TOUCH]
    minutes = SPAN / 60.0  # per episode, both hands together
    assert c["false_alarms_per_min"] == pytest.approx(len(runs) / minutes)
    assert c["precision"] == pytest.approx(10 / 15)  # 10 true alarmed warnings, 5 false
    assert c["median_lead_s"] == pytest.approx(0.5)
    assert bench.scored_minutes(w)[0] == pytest.approx(minutes)


def test_done_criteria_read_the_all_subset():
    figs = _score(*_corpus(_perfect(0.5), np.random.default_rng(5)))
    done = bench.done_criteria(figs)
    assert len(done) == 4 and all(done.values())
    late = bench.done_criteria(_score(*_corpus(_perfect(0.1), np.random.default_rng(6))))
    assert not late["slip 0.5 s: touch median lead >= 0.2 s at precision >= 0.8"]


def test_offline_rows_of_a_small_synthetic_corpus_score_every_detector():
    from dtwm_data.synth import SynthConfig

    models = bench.load_models("")  # the bundled checkpoint's touch detector and twin
    w, events = bench.offline_rows(SynthConfig(episodes=3, seed=5, video=False), models, stride=6)
    assert set(w.scores) == set(bench.DETECTORS) and len(w.t) > 0
    assert np.isfinite(w.scores[TOUCH][:, :4]).all()
    assert ((w.scores[TOUCH][:, :4] >= 0) & (w.scores[TOUCH][:, :4] <= 1)).all()
    figs = _score(w, events, n_boot=20)
    assert figs["n_episodes"] == 3 and "release" in figs
    noise = np.random.default_rng(0).normal(size=(len(w.t), len(bench.MOTION_NAMES)))
    gain = bench.motion_gain(w, noise, events, n_boot=20)
    assert set(gain) <= {f"{k}_0.5/{d}" for k in bench.KINDS for d in (TOUCH, VISION)} and gain
    for g in gain.values():
        assert g["gain"] == pytest.approx(g["auc_with_motion"] - g["auc_alone"])


def test_online_rows_pair_published_warnings_with_the_baselines_on_the_same_window():
    from types import SimpleNamespace

    from dtwm_data.slip_fit import synthetic_content_samples
    from dtwm_data.synth import SynthConfig, plan_corpus, simulate_episode
    from dtwm_msg_adapters.prediction import WARNING_CHANNELS

    models = bench.load_models("")
    config = SynthConfig(episodes=1, seed=5, frames=(200, 200), video=False)
    content = simulate_episode(plan_corpus(config)[0], config)
    s = synthetic_content_samples(content, 1)
    touch = models[TOUCH].warn(s.touch, s.vision)
    recs = []
    for k in (20, 50, 80, 300):  # 300: past the episode, left out
        rows = [int(np.flatnonzero((s.frame == k) & (s.hand == h))[0]) if k in s.frame else None
                for h in (0, 1)]
        vals = {f: np.array([touch[r, i] if r is not None else 0.0 for r in rows])
                for i, f in enumerate(WARNING_CHANNELS.values())}
        planner = SimpleNamespace(visible=None, observed_visible=None, **vals)
        recs.append(SimpleNamespace(t_k_ns=int(round(content.ts[min(k, 199)] * 1e9)), planner=planner))
    w, agree = bench.online_rows(recs, content, models)
    assert len(w.t) == 2 * 3 and agree["max_abs_diff"] < 1e-9  # published == recomputed
    assert agree["motion"].shape == (6, len(bench.MOTION_NAMES))
    np.testing.assert_allclose(w.t[:3], (content.ts[[20, 50, 80]] - content.ts[0]))


def test_corpus_rows_read_releases_from_the_contact_series(tmp_path):
    from dtwm_data.synth import SynthConfig, plan_corpus, simulate_episode, synthesize_corpus

    config = SynthConfig(episodes=2, seed=5, frames=(240, 240), video=False)
    folders = synthesize_corpus(tmp_path / "corpus", config=config)
    w, events = bench.corpus_rows(folders, bench.load_models(""), stride=6)
    assert set(w.episode.tolist()) == {str(f) for f in folders}
    # the contact series' let-gos are the world's, seen once the let-go ramp has emptied the grid
    for plan, folder in zip(plan_corpus(config), folders):
        truth = bench.episode_events(simulate_episode(plan, config))
        for h in (0, 1):
            got = [t for t, slip in events[(str(folder), h)]]
            want = [t for t, _ in truth[(plan.index, h)]]
            assert all(slip is None for _, slip in events[(str(folder), h)])
            assert len(got) == len(want) and np.allclose(got, want, atol=3.5 / 30)
    figs = _score(w, events, n_boot=20)
    assert "slip" not in figs and "release" in figs  # no slip is known from contact alone


def test_corpus_rows_read_the_recorded_events_slips_included(tmp_path):
    from dtwm_data.synth import SynthConfig, plan_corpus, simulate_episode, synthesize_corpus

    config = SynthConfig(episodes=2, seed=5, frames=(240, 240), video=False)
    folders = synthesize_corpus(tmp_path / "corpus", config=config)
    w, events = bench.corpus_rows(folders, bench.load_models(""), stride=6, recorded=True)
    for plan, folder in zip(plan_corpus(config), folders):
        truth = bench.episode_events(simulate_episode(plan, config))
        for h in (0, 1):  # the same let-gos and causes as the re-simulated world, on the bag clock
            got, want = events[(str(folder), h)], truth[(plan.index, h)]
            assert [s for _, s in got] == [s for _, s in want]
            assert np.allclose([t for t, _ in got], [t for t, _ in want], atol=1.5 / 30)
    (folders[0] / "synth_events.json").unlink()
    with pytest.raises(FileNotFoundError):
        bench.corpus_rows(folders[:1], bench.load_models(""), stride=6, recorded=True)


def test_precision_points_find_the_lowest_threshold_reaching_the_target():
    from benchmarks import slip_warning_points as points

    # touch: 1.0 from 0.5 s before each event, 0.6 on a 1 s run far from any event
    def graded(t, hand, rng):
        out = _perfect(0.5)(t, hand, rng)
        out[(t >= 45.0 - 1e-9) & (t <= 46.0 + 1e-9)] = 0.6 if hand == 0 else 0.0
        return out

    w, events = _corpus(graded, np.random.default_rng(7))
    low = points.point(w, events, "slip", 0.5, TOUCH, 0.5)  # the false run alarms too
    assert low["precision"] < 0.8 and low["recall"] == 1.0
    table = points.points_table(w, events, {TOUCH: ALL_AT, VISION: ALL_AT}, 0.8)
    row = next(r for r in table.splitlines() if r.startswith("| slip | 0.5 s | touch"))
    assert "| 1.000 | 1.000 / 1.000 | 0.50 |" in row  # only the true alarms' score reaches 0.8


def _saved_run(folder, w, events, thresholds):
    import json

    folder.mkdir()
    bench.save_rows(folder, w, events)
    (folder / "summary.json").write_text(json.dumps({"thresholds": thresholds}))
    return folder


def test_pooled_runs_score_as_one_run_with_every_episode_its_own_cluster(tmp_path):
    from benchmarks import slip_warning_points as points

    thr = {TOUCH: ALL_AT, VISION: ALL_AT}
    rng = np.random.default_rng(3)
    a = _saved_run(tmp_path / "a", *_corpus(_perfect(0.3, false_runs=[(45.0, 45.5)]), rng), thr)
    b = _saved_run(tmp_path / "b", *_corpus(_perfect(0.3), rng), thr)
    w, events, _ = points.pool_runs([a, b])
    assert len(set(w.episode.tolist())) == 2 * EPISODES  # bag 0 of run a is not bag 0 of run b
    figs = bench.score_warnings(w, events, thr, n_boot=50)
    slip = figs["slip"]["0.5"][TOUCH]
    # run a: per episode 3 true alarms (0.3 s before the slip) and 6 false (45.0-45.5 s); b: 3 true
    assert slip["precision"] == pytest.approx((2 * EPISODES * 3) / (EPISODES * (3 + 6) + EPISODES * 3))
    assert slip["median_lead_s"] == pytest.approx(0.3)
    text = points.pooled_report([a, b], n_boot=50)
    assert f"{2 * EPISODES} episodes" in text and "NOT met" in text  # precision 0.5 < 0.8
    other = _saved_run(tmp_path / "c", *_corpus(_perfect(0.3), rng), {TOUCH: {**ALL_AT, OUTPUTS[0]: 0.9},
                                                                        VISION: ALL_AT})
    with pytest.raises(SystemExit, match="thresholds differ"):
        points.pool_runs([a, other])

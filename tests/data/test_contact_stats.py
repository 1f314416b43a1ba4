"""Contact/force statistics on hand-made arrays with known answers, the AUC machinery, the
release predictor, and the planted effect on a synthetic corpus."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sklearn.metrics import roc_auc_score

from dtwm_data import channels, keys
from dtwm_data import contact_stats as cs

T = keys.CLIP_FRAMES


def series(n):
    """n clips, both hands in contact all along with force 10 and CoP (10, 10)."""
    force = np.full((n, T, 2), 10.0)
    area = np.full((n, T, 2), 0.2)
    contact = np.ones((n, T, 2), dtype=bool)
    cop = np.full((n, T, 2, 2), 10.0)
    return force, area, contact, cop


def release(force, area, contact, cop, clip, hand, frame):
    contact[clip, frame:, hand] = False
    force[clip, frame:, hand] = 0.0
    area[clip, frame:, hand] = 0.0
    cop[clip, frame:, hand] = np.nan


def test_chunk_rates_match_hand_counts():
    f, a, c, p = series(5)
    release(f, a, c, p, clip=1, hand=0, frame=20)  # left lets go in chunk 1 (stays released)
    f[2, 15:, 0] = 13.0  # +30% in chunk 1: > 20%, not > 50%
    f[2, 30:, 0] = 16.0  # +60% in chunk 2
    p[3, 35:, 1] = [10.0, 13.0]  # CoP moves 3 cells in chunk 2 only
    p[3, 14, 1] = [11.0, 11.0]  # ... and 1.41 cells in chunk 1 (not > 2)
    release(f, a, c, p, clip=4, hand=0, frame=30)  # both hands let go in chunk 2:
    release(f, a, c, p, clip=4, hand=1, frame=40)  # the merged state changes once
    s = cs.ContactSeries(f, a, c, p, [f"e{i}" for i in range(5)])
    r1, r2 = cs.chunk_rates(s, 1), cs.chunk_rates(s, 2)
    assert r1["hand_change"] == pytest.approx(1 / 10) and r2["hand_change"] == pytest.approx(3 / 10)
    assert r1["merged_change"] == 0.0 and r2["merged_change"] == pytest.approx(1 / 5)
    # clip 1 left drops to 0 (a 100% change); clip 2 left +30% / +60%
    assert r1["force_change_20"] == pytest.approx(2 / 10) and r1["force_change_50"] == pytest.approx(1 / 10)
    assert r2["force_change_20"] == pytest.approx(4 / 10) and r2["force_change_50"] == pytest.approx(4 / 10)
    # CoP: released frames have none and are skipped; only clip 3 right moves > 2 cells, chunk 2
    assert r1["cop_move"] == 0.0 and r1["n_hands_with_cop"] == 10
    assert r2["cop_move"] == pytest.approx(1 / 9) and r2["n_hands_with_cop"] == 9  # clip 4 left: no CoP
    np.testing.assert_array_equal(cs.released(s, 1)[:, 0], [False, True, False, False, False])
    np.testing.assert_array_equal(cs.released(s, 2)[4], [True, True])


def test_observed_trend_and_terciles():
    f = np.zeros((1, T, 2))
    f[0, :4, 0], f[0, 9:13, 0] = 8.0, 4.0  # decays from 8 to 4: (4 - 8) / 4 = -1
    f[0, :13, 1] = 2.0
    f[0, 9:13, 1] = [3.0, 3.0, 3.0, 6.0]  # (3.75 - 2) / 6
    np.testing.assert_allclose(cs.observed_trend(f)[0], [-1.0, 1.75 / 6])
    g = cs.trend_groups(np.array([0.5, -2.0, 0.0, 3.0, -0.1, 0.2]))
    np.testing.assert_array_equal(g, [2, 0, 1, 2, 0, 1])


def test_release_by_trend_counts():
    # 9 hands (in 9 clips, left only): trends -3..-1 decaying, 0 steady, +1..+3 rising
    n = 9
    f, a, c, p = series(n)
    c[:, :, 1] = False
    f[:, :, 1] = 0
    for i, trend in enumerate([-0.6, -0.5, -0.4, 0.0, 0.01, -0.01, 0.4, 0.5, 0.6]):
        f[i, :4, 0] = 10.0 * (1 - trend)  # (10 - early) / 10 = trend
    for i in (0, 1, 6):  # two decaying and one rising hand let go; no steady one does
        release(f, a, c, p, clip=i, hand=0, frame=20)
    release(f, a, c, p, clip=4, hand=0, frame=35)  # a steady hand lets go in chunk 2
    s = cs.ContactSeries(f, a, c, p, [f"e{i}" for i in range(n)])
    t1, t2 = cs.release_by_trend(s, 1), cs.release_by_trend(s, 2)
    assert (t1["release_decaying"], t1["release_steady"], t1["release_rising"]) == pytest.approx((2 / 3, 0, 1 / 3))
    assert t2["release_steady"] == pytest.approx(1 / 3) and t2["ratio_decaying"] == pytest.approx(2.0)
    assert t1["n_hands"] == 9


def test_release_features_from_grids():
    lay = channels.layout("left")
    taxels = lay.pressure_index
    pressure = np.zeros((13, 2, 21, 21), dtype=np.float32)
    for t in range(13):
        v = np.zeros(lay.num_channels, dtype=np.float32)
        v[taxels[:10]] = 0.5 if t < 4 else 0.25  # 10 taxels pressed; force 5 -> 2.5
        v[lay.flexion_index] = 1.0  # flexion never counts
        pressure[t, 0] = channels.channels_to_grid(v, "left", fill=0.0)
    feats = cs.release_features(pressure)
    assert feats.shape == (2, len(keys.RELEASE_FEATURES))
    force, area, trend, in_contact = feats[0]
    assert force == pytest.approx(2.5) and area == pytest.approx(10 / len(taxels))
    assert trend == pytest.approx((2.5 - 5.0) / 2.5) and in_contact == 1.0
    np.testing.assert_array_equal(feats[1], [0, 0, 0, 0])
    with pytest.raises(ValueError, match="13, 2, 21, 21"):
        cs.release_features(pressure[:12])


def test_weighted_auc_matches_sklearn_and_resampling():
    rng = np.random.default_rng(0)
    y = rng.random(200) < 0.3
    s = np.round(rng.normal(size=200) + y, 1)  # rounding makes ties
    assert cs.weighted_auc(s, y, np.ones((1, 200)))[0] == pytest.approx(roc_auc_score(y, s))
    w = rng.integers(0, 4, size=200)
    rep = np.repeat(np.arange(200), w)
    assert cs.weighted_auc(s, y, w[None])[0] == pytest.approx(roc_auc_score(y[rep], s[rep]))


def test_episode_bootstrap_weights_resample_whole_episodes():
    groups = np.array(["a", "a", "b", "c", "c", "c"], dtype=object)
    ws = np.concatenate(list(cs.episode_bootstrap_weights(groups, 50, np.random.default_rng(1))))
    assert ws.shape == (50, 6)
    assert np.all(ws[:, 0] == ws[:, 1]) and np.all(ws[:, 3] == ws[:, 5])  # same episode, same count
    assert np.all(ws[:, [0, 2, 3]].sum(axis=1) == 3)  # three episodes drawn per resample


def test_predictor_fit_save_load(tmp_path):
    rng = np.random.default_rng(0)
    n = 400
    feats = np.stack([rng.uniform(1, 20, n), rng.uniform(0.03, 0.3, n), rng.normal(0, 0.5, n), np.ones(n)], 1)
    y = rng.random(n) < 1 / (1 + np.exp(-(3 * np.abs(feats[:, 2]) - 2)))
    pred = cs.ReleasePredictor.fit(feats, y, chunk=1)
    path = pred.save(tmp_path / keys.RELEASE_PREDICTOR_FILES[1])
    back = cs.ReleasePredictor.load(path)
    np.testing.assert_allclose(back.predict_proba(feats), pred.predict_proba(feats))
    assert back.horizon == (1, 16) and cs.ReleasePredictor.load(pred.save(tmp_path / "c2.json")).chunk == 1
    p = pred.predict_proba(feats)
    assert np.all((p >= 0) & (p <= 1))
    assert roc_auc_score(y, p) > 0.7  # learned the |trend| effect
    doc = json.loads(path.read_text())
    doc["format"] = "other"
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="bad.json.*format"):
        cs.ReleasePredictor.load(tmp_path / "bad.json")
    with pytest.raises(FileNotFoundError, match="dtwm stats"):
        cs.ReleasePredictor.load(tmp_path / "missing.json")


def test_release_probability_is_nan_without_contact():
    pred = cs.ReleasePredictor(chunk=2, use_trend=True, mean=np.zeros(4), scale=np.ones(4),
                               coef=np.array([0.0, 0.0, 0.0, 1.0]), intercept=0.0)
    pressure = np.zeros((13, 2, 21, 21), dtype=np.float32)
    lay = channels.layout("right")
    v = np.zeros(lay.num_channels, dtype=np.float32)
    v[lay.pressure_index[:20]] = 0.4
    pressure[:, 1] = channels.channels_to_grid(v, "right", fill=0.0)
    prob = pred.release_probability(pressure)
    assert np.isnan(prob[0]) and prob[1] == pytest.approx(0.5)  # trend 0 -> logit 0
    assert pred.horizon == (17, 32)


def test_table_markdown_and_json(tmp_path):
    rng = np.random.default_rng(0)
    f, a, c, p = series(60)
    for i in range(60):
        f[i, :4, :] = 10.0 * (1 + rng.normal(0, 0.4, 2))
        for h in range(2):
            if rng.random() < (0.6 if abs(f[i, 0, h] - 10) > 2 else 0.1):
                release(f, a, c, p, clip=i, hand=h, frame=int(rng.integers(13, 45)))
    s = cs.ContactSeries(f, a, c, p, [f"e{i % 12}" for i in range(60)])
    table = cs.contact_table(s, cs.StatsConfig(n_boot=200))
    md, js = cs.write_table(table, tmp_path)
    text = md.read_text()
    assert "| the contact state of a hand changes |" in text and "0.723 / 0.627" in text
    doc = json.loads(js.read_text())
    auc = doc["chunks"]["1"]["auc"]
    assert auc["auc_full_ci"][0] <= auc["auc_full"] <= auc["auc_full_ci"][1]
    assert auc["auc_full"] > auc["auc_base"]  # releases follow |trend| here, not force
    assert doc["n_episodes"] == 12


def test_stats_command_on_the_synthetic_corpus(synth_corpus, tmp_path, capsys):
    """`dtwm stats --corpus` end to end: channel statistics over the training clips, the table,
    both release predictors, all loadable."""
    from dtwm_ros.cli import main

    assert main(["stats", "--corpus", str(synth_corpus), "--out", str(tmp_path),
                 "--n-boot", "100", "--no-progress"]) == 0
    text = capsys.readouterr().out
    doc = json.loads((tmp_path / keys.CONTACT_TABLE_JSON).read_text())
    stats = channels.ChannelStats.load(tmp_path / keys.CHANNEL_STATS_FILE)
    assert f"analysing {doc['n_clips']} clips (split 'train'" in text
    assert stats.count["left"] == doc["n_clips"] * keys.CLIP_FRAMES  # training frames only
    assert 0 < doc["chunks"]["1"]["n_hands_in_contact"] <= 2 * doc["n_clips"]
    for chunk in (1, 2):
        pred = cs.ReleasePredictor.load(tmp_path / keys.RELEASE_PREDICTOR_FILES[chunk])
        assert pred.chunk == chunk and pred.use_trend
        assert pred.metrics["auc_full"] == pytest.approx(doc["chunks"][str(chunk)]["auc"]["auc_full"])


def test_planted_effect_in_the_synthetic_world():
    """The synthetic world plants the paper's effect (steady grasps persist, decaying and rising
    ones let go); the table must show it. 60 episodes of the synthesiser's tactile streams --
    the grids it writes to pressure_grids.npz -- without rendering video, so it takes seconds."""
    from dtwm_data.synth import SynthConfig, plan_corpus, simulate_episode

    cfg = SynthConfig(episodes=60, seed=3, frames=(300, 400), video=False)
    parts = []
    for plan in plan_corpus(cfg):
        grids = simulate_episode(plan, cfg).grids
        pressure = np.stack([grids[h] for h in keys.HANDS], axis=1)  # (T, 2, 21, 21)
        n = pressure.shape[0] // T
        clips = pressure[: n * T].reshape(n, T, 2, 21, 21)  # contiguous 49-frame clips
        parts.append(cs.ContactSeries.from_pressure(clips, [str(plan.relpath)] * n))
    table = cs.contact_table(cs.ContactSeries.concat(parts), cs.StatsConfig(n_boot=300))
    c1 = table["chunks"]["1"]
    steady = c1["trend"]["release_steady"]
    assert 1.5 * steady < c1["trend"]["release_decaying"], c1["trend"]
    assert 1.5 * steady < c1["trend"]["release_rising"], c1["trend"]
    assert c1["auc"]["auc_full"] > c1["auc"]["auc_base"], c1["auc"]
    assert c1["auc"]["auc_gain_ci"][0] > 0, c1["auc"]  # the gain holds over episodes


@pytest.mark.parametrize("field, value, match", [
    ("intercept", float("nan"), "intercept must be finite"),
    ("intercept", float("inf"), "intercept must be finite"),
    ("trend_clip", float("nan"), "trend_clip must be a positive number"),
    ("coef", [1e308, -1e308, 0.0, 0.0], "coef must be 4 finite values of magnitude"),
    ("scale", [1e-300, 1.0, 1.0, 1.0], "scale must be >= 1e-12"),
])
def test_corrupt_release_predictor_file_is_refused_with_file_and_field(tmp_path, field, value,
                                                                        match):
    """Each of these loaded before and predicted NaN (reported as status OK by the node)."""
    pred = cs.ReleasePredictor(chunk=1, use_trend=True, mean=np.zeros(4), scale=np.ones(4),
                               coef=np.array([0.1, 1.0, 0.5, 0.5]), intercept=0.0)
    path = pred.save(tmp_path / keys.RELEASE_PREDICTOR_FILES[1])
    doc = json.loads(path.read_text())
    doc[field] = value
    path.write_text(json.dumps(doc))  # json writes NaN / Infinity literals, as a bad writer would
    with pytest.raises(ValueError, match=rf"{path.name}: .*{match}"):
        cs.ReleasePredictor.load(path)
    models, errors = cs.load_release_predictors(tmp_path)
    assert set(models) == set() and match in errors[1] and "dtwm stats" in errors[2]
    with pytest.raises(ValueError, match="release features must be finite"):
        pred.predict_proba(np.array([[np.nan, 0.1, 0.0, 1.0]]))

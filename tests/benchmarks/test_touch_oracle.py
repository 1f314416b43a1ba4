"""The touch oracle (benchmarks/touch_oracle.py): its statistics on known answers, and the gain
of touch over generous vision features on a small synthetic corpus (issue #10's gate)."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks import touch_oracle as oracle

# 50 episodes, 3 folds and small boosters: about 15 s on 2 cores; the benchmark's defaults
# (600 episodes, 5 folds, 100 iterations) give the committed figures.
SMALL = oracle.OracleConfig(episodes=50, seed=3, n_splits=3, n_boot=200, max_iter=30,
                            max_leaf_nodes=15, learning_rate=0.15)


@pytest.fixture(scope="module")
def small_result():
    return oracle.run(SMALL)


def test_touch_explains_what_vision_cannot(small_result):
    disp = small_result["displacement"]
    overall, holding = disp["all"]["mean"], disp["holding"]["mean"]
    assert overall["gain"] >= 0.2 and overall["gain_ci"][0] > 0.1, overall
    assert holding["gain"] >= 0.3 and holding["gain_ci"][0] > 0.2, holding
    # vision itself is a strong baseline: it removes a large part of the copy-last error
    assert disp["all"]["vision_vs_copy"]["gain"] > 0.35, disp["all"]["vision_vs_copy"]
    auc = small_result["release_auc"]["36_frames"]
    assert 0.3 < auc["rate"] < 0.7 and auc["n"] > 200, auc
    assert auc["vision"] <= 0.65 and auc["touch"] >= 0.85, auc
    assert auc["gain_ci"][0] > 0.2, auc
    table = oracle.report(small_result)
    assert table.count("\n| all |") == 4 and "| within 36 frames |" in table
    assert len(small_result["targets"]) == 3


def test_error_gain_and_auc_on_known_answers():
    rng = np.random.default_rng(0)
    groups = np.repeat(np.arange(40), 5)
    base = np.full(200, 4.0)
    r = oracle.error_gain(base, np.full(200, 1.0), groups, 200, rng)
    assert r["gain"] == pytest.approx(0.75) and r["gain_ci"] == pytest.approx([0.75, 0.75])
    y = np.arange(200) % 2 == 0
    perfect, useless = y.astype(float), np.full(200, 0.5)
    a = oracle.auc_pair(useless, perfect, y, groups, 200, rng)
    assert a["vision"] == pytest.approx(0.5) and a["touch"] == pytest.approx(1.0)
    assert a["gain_ci"][0] == pytest.approx(0.5)


def test_frames_since_the_latest_event():
    out = oracle._since([10, 30], np.array([5, 10, 29, 40]))
    np.testing.assert_array_equal(out, [np.nan, 0, 19, 10])
    assert np.isnan(oracle._since([], np.array([3]))).all()


def test_config_validation():
    with pytest.raises(ValueError, match="episodes"):
        oracle.OracleConfig(episodes=4)
    with pytest.raises(ValueError, match="learning_rate"):
        oracle.OracleConfig(learning_rate=0.0)
    cfg = oracle.OracleConfig(episodes=20, seed=3)
    assert oracle.OracleConfig.from_dict(cfg.to_dict()) == cfg and cfg.to_dict()["frames"] == [150, 400]

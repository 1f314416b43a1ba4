"""The touch oracle (benchmarks/touch_oracle.py): its statistics on known answers, and the gain
of touch over what the frames show, at windows ending at every K, on a small synthetic corpus
(issue #25's gate)."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks import touch_oracle as oracle

# 40 episodes, windows every 12 frames, 3 folds and small boosters: about 15 s on 2 idle cores;
# the benchmark's defaults (600 episodes, stride 6, 5 folds, 100 iterations) give the figures.
SMALL = oracle.OracleConfig(episodes=40, seed=3, n_splits=3, n_boot=200, max_iter=25,
                            max_leaf_nodes=15, learning_rate=0.15, stride=12)


@pytest.fixture(scope="module")
def small_result():
    return oracle.run(SMALL)


def test_touch_explains_what_vision_cannot(small_result):
    disp = small_result["displacement"]
    overall, holding = disp["all"]["euclidean"]["mean"], disp["holding"]["euclidean"]["mean"]
    assert overall["gain"] >= 0.05 and overall["gain_ci"][0] > 0.0, overall
    assert holding["gain"] >= 0.1 and holding["gain_ci"][0] > 0.0, holding
    # vision itself is a real baseline: it removes a large part of the copy-last error
    assert disp["all"]["euclidean"]["vision_vs_copy"]["gain"] > 0.2, disp["all"]["euclidean"]
    auc = small_result["release_auc"]["16_frames"]
    assert 0.05 < auc["rate"] < 0.5 and auc["n"] > 200, auc
    assert auc["vision"] <= 0.72 and auc["touch"] >= 0.85, auc
    assert auc["gain_ci"][0] > 0.1, auc
    table = oracle.report(small_result)
    assert table.count("\n| all |") == 4 and "| within 16 frames |" in table
    assert len(small_result["targets"]) == 3


def test_windows_end_at_every_stride_not_at_clip_starts():
    assert oracle.window_ends(100, 6).tolist() == [12, 18, 24, 30, 36, 42, 48, 54, 60]
    assert oracle.window_ends(48, 6).size == 0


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


def test_config_validation():
    with pytest.raises(ValueError, match="episodes"):
        oracle.OracleConfig(episodes=4)
    with pytest.raises(ValueError, match="stride"):
        oracle.OracleConfig(stride=0)
    with pytest.raises(ValueError, match="learning_rate"):
        oracle.OracleConfig(learning_rate=0.0)
    cfg = oracle.OracleConfig(episodes=20, seed=3)
    assert oracle.OracleConfig.from_dict(cfg.to_dict()) == cfg and cfg.to_dict()["frames"] == [150, 400]

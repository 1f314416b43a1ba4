"""Bootstrap and normal intervals, run averaging and run pairings."""

from __future__ import annotations

import numpy as np
import pytest

from dtwm_eval import stats


def test_bootstrap_agrees_with_the_normal_approximation_on_many_clips():
    rng = np.random.default_rng(7)
    diff = rng.normal(-0.025, 0.08, size=3000)
    boot = stats.bootstrap_ci(diff)
    norm = stats.normal_ci(diff)
    assert boot.mean == pytest.approx(diff.mean()) == pytest.approx(norm.mean)
    half = (norm.high - norm.low) / 2
    assert abs(boot.low - norm.low) < 0.05 * half
    assert abs(boot.high - norm.high) < 0.05 * half
    assert boot.method == "bootstrap" and norm.method == "normal" and boot.n == 3000


def test_paper_procedure_switches_to_normal_above_400_clips():
    rng = np.random.default_rng(0)
    assert stats.mean_difference_ci(rng.normal(size=400)).method == "bootstrap"
    assert stats.mean_difference_ci(rng.normal(size=401)).method == "normal"


def test_bootstrap_is_reproducible_and_drops_nan():
    d = np.r_[np.random.default_rng(3).normal(0.1, 1, 120), np.nan]
    a, b = stats.bootstrap_ci(d), stats.bootstrap_ci(d)
    assert a == b and a.n == 120
    c = stats.bootstrap_ci(d, seed=1)
    assert (c.low, c.high) != (a.low, a.high)
    assert a.low < a.mean < a.high
    assert stats.bootstrap_ci(d, resamples=20_000).low == a.low  # the paper's default is 20,000


def test_per_clip_run_average_then_pairing():
    a = {("c1", "1"): 0.5, ("c1", "2"): 0.3, ("c2", "1"): 0.2, ("c2", "2"): np.nan, ("c3", "1"): np.nan}
    avg = stats.average_over_runs(a)
    assert avg == {"c1": pytest.approx(0.4), "c2": pytest.approx(0.2)}
    ids, va, vb = stats.paired(avg, {"c1": 0.1, "c2": 0.3, "c4": 1.0})
    assert ids == ["c1", "c2"]
    np.testing.assert_allclose(va - vb, [0.3, -0.1])


def test_run_pairings_and_std_reproduce_the_paper_tables():
    """Table 'Individual runs' (held-out episodes): 7 of 9 pairings, mean 0.4905 +- 0.0328."""
    control = [0.5281, 0.4677, 0.4758]
    method = [0.4777, 0.4571, 0.4612]
    assert stats.run_pairing_wins(method, control) == (7, 9)
    mean, std = stats.mean_std_over_runs(control)
    assert round(mean, 4) == 0.4905 and round(std, 4) == 0.0328
    assert stats.run_pairing_wins([15.1], [15.0], lower_is_better=False) == (1, 1)


def test_win_share():
    assert stats.win_share({"a": 2.0, "b": 1.0, "c": 5.0}, {"a": 1.0, "b": 1.0, "c": 4.0}, True) == pytest.approx(2 / 3)


def _hand_written_bootstrap(d, resamples, seed, level, chunk=1000):
    """The percentile bootstrap bootstrap_ci computed before it used scipy (the reference)."""
    rng = np.random.default_rng(seed)
    means = np.empty(resamples)
    for s in range(0, resamples, chunk):
        k = min(chunk, resamples - s)
        means[s:s + k] = d[rng.integers(0, len(d), size=(k, len(d)))].mean(axis=1)
    tail = 100.0 * (1.0 - level) / 2.0
    return np.percentile(means, [tail, 100.0 - tail])


@pytest.mark.parametrize("n, resamples, seed, level", [(2, 500, 0, 0.95), (37, 20_000, 3, 0.95),
                                                       (400, 2_500, 1, 0.9)])
def test_bootstrap_ci_equals_the_hand_written_percentile_bootstrap(n, resamples, seed, level):
    d = np.random.default_rng(n).normal(0.3, 1.0, n)
    got = stats.bootstrap_ci(d, resamples=resamples, seed=seed, level=level)
    low, high = _hand_written_bootstrap(d, resamples, seed, level)
    assert abs(got.low - low) < 1e-12 and abs(got.high - high) < 1e-12
    assert got.n == n and got.mean == pytest.approx(d.mean(), abs=1e-15)


def test_bootstrap_ci_of_one_clip_is_that_clip():
    got = stats.bootstrap_ci([0.25, float("nan")])
    assert (got.mean, got.low, got.high, got.n) == (0.25, 0.25, 0.25, 1)


def test_bootstrap_median_brackets_the_median_and_one_value_has_no_interval():
    x = np.random.default_rng(3).normal(10.0, 1.0, 200)
    med, lo, hi = stats.bootstrap_median(x, np.random.default_rng(0))
    assert med == pytest.approx(float(np.median(x)))
    assert lo < med < hi and hi - lo < 0.5  # ~1.25 sigma / sqrt(n) each side
    one = stats.bootstrap_median([4.0], np.random.default_rng(0))
    assert one[0] == 4.0 and np.isnan(one[1]) and np.isnan(one[2])

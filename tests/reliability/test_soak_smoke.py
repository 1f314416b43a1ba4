"""Issue #29 item 5: the soak's 18-second smoke version (the 30-minute run is the benchmark's:
``python benchmarks/node_soak.py --minutes 30 --out docs/results/soak30``). It checks that the
soak ran and reported sane fields; the memory and latency thresholds are the benchmark's."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip("rclpy")

from benchmarks import node_soak  # noqa: E402


def test_rss_slope_is_the_least_squares_line_after_warm_up():
    noise = np.random.default_rng(0).normal(0.0, 0.2, 120)
    rss = [(float(t), 900.0 + 0.5 * t / 60.0 + (30.0 if t < 30 else 0.0) + noise[t])
           for t in range(120)]  # a warm-up step, then 0.5 MiB/min
    fit = node_soak.rss_slope(rss, warmup_s=30.0)
    assert fit["mib_per_min"] == pytest.approx(0.5, abs=0.15) and fit["samples"] == 90
    assert fit["ci95"][0] < fit["mib_per_min"] < fit["ci95"][1]
    assert node_soak.rss_slope(rss[:5], 0.0) is None


def test_memory_samples_fall_at_independent_points_of_a_one_second_cycle():
    """The node predicts once a second: samples locked to 1 s saw the same point of that cycle
    for minutes (``sample_waits``)."""
    waits = node_soak.sample_waits()
    gaps = np.array([next(waits) for _ in range(4000)])
    assert gaps.min() >= 0.5 and gaps.max() <= 1.5 and abs(gaps.mean() - 1.0) < 0.02
    phase = np.cumsum(gaps) % 1.0
    step = np.diff(phase) % 1.0  # each sample's place in the cycle against the one before
    for x in (phase, step):
        deciles = np.histogram(x, bins=10, range=(0.0, 1.0))[0] / len(x)
        assert deciles.min() > 0.08 and deciles.max() < 0.12, deciles
    again = node_soak.sample_waits()
    assert [next(again) for _ in range(3)] == list(gaps[:3])  # the same waits every run


def test_the_interval_allows_for_episodes_of_minutes():
    # no trend: 30 minutes at 1 Hz of 3-minute episodes 80 MiB high or low, the shape of the
    # node's memory in session 23's soaks, plus noise; an i.i.d. interval excluded 0 here
    rng = np.random.default_rng(1)
    level = np.repeat(rng.choice([0.0, 80.0], 10), 180)
    rss = [(float(t), 150.0 + level[t] + rng.normal(0, 5)) for t in range(1800)]
    fit = node_soak.rss_slope(rss, warmup_s=0.0)
    x = np.arange(1800) / 60.0
    iid = np.sqrt(np.var(level, ddof=2) / ((x - x.mean()) ** 2).sum()) * 1.96
    lo, hi = fit["ci95"]
    assert hi - lo > 3 * 2 * iid  # several times the i.i.d. width
    assert lo < 0.0 < hi


def test_the_floor_slope_sees_a_leak_under_the_peaks():
    rng = np.random.default_rng(2)
    t = np.arange(1200)
    peaks = np.where(rng.random(1200) < 0.3, rng.uniform(0, 100, 1200), 0.0)  # in flight
    flat = [(float(s), 200.0 + p) for s, p in zip(t, peaks)]
    leak = [(float(s), 200.0 + 2.0 * s / 60 + p) for s, p in zip(t, peaks)]
    assert node_soak.rss_slope(flat, 0.0)["floor_mib_per_min"] == pytest.approx(0.0, abs=0.05)
    assert node_soak.rss_slope(leak, 0.0)["floor_mib_per_min"] == pytest.approx(2.0, abs=0.05)
    assert node_soak.rss_slope(leak[:200], 0.0)["floor_mib_per_min"] is None  # under 5 minutes


def test_each_series_gets_its_own_slope():
    rows = [(float(t), 900.0 + 1.0 * t / 60, 200.0 + 1.0 * t / 60, 700.0, 850.0 - 2.0 * t / 60,
             20.0 + 1.0 * t / 60) for t in range(120)]
    # the sum grows with the node's process, all of it the self-evaluation's; the PSS falls
    by = node_soak._slopes(rows, warmup_s=0.0)
    assert by["node_rss_mib"]["mib_per_min"] == pytest.approx(1.0)
    assert by["model_rss_mib"]["mib_per_min"] == pytest.approx(0.0, abs=1e-9)
    assert by["pss_mib"]["mib_per_min"] == pytest.approx(-2.0)
    assert by["node_less_self_eval_mib"]["mib_per_min"] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.slow
def test_short_soak_runs_and_reports(tmp_path, capsys):
    # 18 s: a third of it is warm-up, the rest the 12 samples of the RSS line (10 needed); each
    # second longer costs the suite a second of a predictor at full tilt on its two cores
    assert node_soak.main(["--minutes", "0.3", "--frames", "60", "--out", str(tmp_path)]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["predictions"] >= 1
    assert s["rss_mib"]["samples"] >= 16 and s["rss_mib"]["min"] > 0
    assert s["rss_slope"] is not None and math.isfinite(s["rss_slope"]["mib_per_min"])
    assert s["latency_ms"]["p90"] > 0 and s["budget_ms"] == node_soak.BUDGET_MS
    assert isinstance(s["windows_dropped"], int)
    out = capsys.readouterr().out
    assert "RSS slope after" in out and "budget" in out
    assert (tmp_path / "rss.csv").read_text().startswith(
        "t_s,rss_mib,node_rss_mib,model_rss_mib,pss_mib,self_eval_mib\n")
    by = s["slopes_by_series"]
    assert set(by) == {"node_rss_mib", "model_rss_mib", "pss_mib", "self_eval_mib",
                       "node_less_self_eval_mib"}
    assert all(math.isfinite(v["mib_per_min"]) for v in by.values())
    assert 0 <= s["self_eval_mib"]["median"] < s["node_rss_mib"]["median"]
    rows = [list(map(float, line.split(","))) for line in
            (tmp_path / "rss.csv").read_text().splitlines()[1:]]
    # the model process is sampled, and the sum is the two processes' RSS
    assert all(r[3] > 100 and r[1] == pytest.approx(r[2] + r[3], abs=0.2) for r in rows)
    assert "by series: node" in out
    # what the self-evaluation scored and shed is reported beside the memory it held
    counts = s["self_eval_counts"]
    assert {"scored", "dropped/pending_cap"} <= set(counts) and counts["scored"] >= 0
    assert "self-evaluation since start: scored" in out
    assert s["received"]["window/camera/received"] >= s["rss_mib"]["samples"]  # 30 Hz
    assert s["camera_missed_frames"] >= 0 and "camera frames missed (stamp gaps)" in out
    assert s["cpu_by_minute"] and "machine CPU % by minute" in out


def test_missed_frames_are_bucketed_by_minute():
    steps = [(100.0 + 5, 3), (100.0 + 50, 4), (100.0 + 130, 10)]  # cumulative counts
    assert node_soak._by_minute(steps, 100.0) == {0: 4, 2: 6}
    assert node_soak._by_minute([], 100.0) == {}


def test_cpu_by_minute_splits_busy_and_steal():
    # (s, busy, steal, total) jiffies: minute 0 half busy, minute 1 a quarter stolen
    cpu = [(0.0, 0, 0, 0), (59.0, 50, 0, 100), (60.0, 50, 0, 100), (119.0, 60, 25, 200)]
    assert node_soak.cpu_by_minute(cpu) == {0: {"busy": 50.0, "steal": 0.0},
                                            1: {"busy": 10.0, "steal": 25.0}}
    busy, steal, total = node_soak._cpu_jiffies()
    assert 0 <= busy <= total and 0 <= steal <= total

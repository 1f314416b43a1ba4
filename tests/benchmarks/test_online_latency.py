"""benchmarks/online_latency.py: latency from the t_K camera frame's arrival to the 36th frame's,
stage medians and the sustained-rate verdict (the ROS graph itself runs in the benchmark)."""

from __future__ import annotations

import threading

import pytest

from benchmarks import online_latency as bench


def _listener():
    lis = bench.ArrivalListener.__new__(bench.ArrivalListener)  # no ROS node: fields only
    lis.lock = threading.Lock()
    lis.camera, lis.frames, lis.plans, lis.timings = {}, {}, [], []
    lis.dropped, lis.emitted, lis._seen_predictions = 0, 0, 0
    return lis


def test_latency_is_camera_arrival_to_the_first_arrival_of_the_last_stamp():
    lis = _listener()
    p = 33_333_333
    lis.camera.update({0: 10.0, 8 * p: 10.3})
    lis.frames[36 * p] = 10.5  # prediction t_K = 0: its 36th frame
    lis.frames[44 * p] = 11.2  # prediction t_K = 8p
    lis.plans += [(0, 36 * p), (8 * p, 36 * p), (16 * p, 36 * p)]  # the third: frame not yet in
    assert lis.latencies() == pytest.approx([0.5, 0.9])


def test_report_names_the_shortest_clean_period_and_the_targets():
    stages = bench.stage_medians([{"inputs": 100.0, "step_1": 50.0}, {"inputs": 120.0, "step_1": 70.0}])
    assert stages == {"inputs": 110.0, "step_1": 60.0}
    results = [
        {"period_s": 1.0, "predictions": 9, "prediction_starts": 9, "windows_dropped": 0,
         "load_before": 1.0, "load_after": 1.2, "stages_ms": stages,
         "latency_s": {"p50": 0.4, "p90": 0.5, "max": 0.7, "n": 9}},
        {"period_s": 0.5, "predictions": 18, "prediction_starts": 18, "windows_dropped": 0,
         "load_before": 1.0, "load_after": 1.2, "stages_ms": {}},
        {"period_s": 0.33, "predictions": 3, "prediction_starts": 27, "windows_dropped": 0,
         "load_before": 1.0, "load_after": 1.2, "stages_ms": {}},  # windows did not form: not sustained
        {"period_s": 0.25, "predictions": 20, "prediction_starts": 36, "windows_dropped": 7,
         "load_before": 1.0, "load_after": 1.2, "stages_ms": {}},
    ]
    text = bench.report(results, [])
    assert "shortest period sustained (0 windows dropped, every start predicted): 0.5 s" in text
    assert ("targets: p90 0.500 s (< 0.6), dropped at 1.0 s 0 of 9 starts, 9 predicted "
            "(0 dropped, all predicted), sustained 0.5 (<= 0.5)") in text
    assert "inputs 110.0" in text


def test_smoke_a_short_replay_into_the_running_predictor(tmp_path, ros_domain_id, capsys):
    """The whole benchmark, once, small: bag, predictor process, replay process, listener."""
    import json

    # 105 frames: four prediction starts, so a loaded machine whose listener misses the t_K frame
    # or the 36th predicted frame of one or two of them still times one (75 frames, three
    # starts, once timed none)
    assert bench.main(["--periods", "1.0", "--episodes", "1", "--frames", "105", "--settle", "6",
                       "--timeout", "240", "--work", str(tmp_path / "work"), "--out", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    (r,) = summary["results"]
    assert r["predictions"] >= 1 and r["latency_s"]["n"] >= 1
    assert 0 < r["latency_s"]["p50"] <= r["latency_s"]["max"] < 60
    assert len(r["latencies_s"]) == r["latency_s"]["n"]
    assert max(r["latencies_s"]) == pytest.approx(r["latency_s"]["max"], abs=1e-4)
    assert r["stages_ms"]["publish"] >= 0 and "step_1" in r["stages_ms"]
    assert "targets:" in capsys.readouterr().out

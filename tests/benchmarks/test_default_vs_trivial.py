"""benchmarks/default_vs_trivial.py: the verdict of each clip-paired margin follows its interval
and the metric's direction; the per-clip file holds every score."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from benchmarks import default_vs_trivial as bench


def _rows(n=30, seed=0):
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n):
        base = {m: float(rng.normal(10, 1)) for m in bench.METRICS}
        model = dict(base, psnr=base["psnr"] + 1.0 + 0.1 * rng.normal(),  # clearly better
                     hand_px_kcrop=base["hand_px_kcrop"] + 2.0 + 0.1 * rng.normal(),  # clearly worse
                     ssim=base["ssim"] + 0.5 * rng.normal())  # noise: unresolved
        rows.append({"clip_id": f"c{i:02d}", "seconds": 0.1, "model": model, "trivial": base})
    return rows


def test_verdicts_follow_the_interval_and_direction(tmp_path):
    table = bench.comparison(_rows())
    assert table["psnr"]["model_better"] and table["psnr"]["low"] > 0
    assert not table["hand_px_kcrop"]["model_better"] and table["hand_px_kcrop"]["low"] > 0
    assert not table["ssim"]["model_better"] and table["ssim"]["low"] < 0 < table["ssim"]["high"]
    text = bench.summarise(table)
    assert "HELD FRAME BETTER" in text and "not resolved" in text and "model better" in text
    bench.write_results(tmp_path, _rows(), table, {"clips": 30})
    with (tmp_path / "per_clip.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 30 and float(rows[0]["psnr_model"]) > float(rows[0]["psnr_held"])


def test_the_world_model_and_touch_switches_parse():
    from benchmarks import online_vs_trivial

    args = bench.parse_args(["--world-model", "motion", "--tactile-scale", "0"])
    assert args.world_model == "motion" and args.tactile_scale == 0.0
    assert bench.parse_args([]).world_model is None  # the checkpoint's own settings
    online = online_vs_trivial.parse_args(["--param", "world_model:=motion", "--param", "tactile_scale:=0.0"])
    assert online.param == ["world_model:=motion", "tactile_scale:=0.0"]
    with pytest.raises(SystemExit):
        online_vs_trivial.parse_args(["--param", "world_model=motion"])

"""benchmarks/default_vs_trivial.py: the verdict of each clip-paired margin follows its interval
and the metric's direction; the per-clip file holds every score."""

from __future__ import annotations

import csv

import numpy as np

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

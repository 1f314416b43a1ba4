"""benchmarks/steps_quality.py: every row measured on the same clips, the intervals against the
best row, and the choice of the fastest row within them."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from benchmarks import steps_quality as bench


def _records(n=24, seed=0):
    rng = np.random.default_rng(seed)
    rows = {"teacher-1": (0.0, 0.1), "teacher-30": (0.0, 3.0), "student-1": (-2.0, 0.1),
            "student-2": (0.0, 0.2)}
    out = []
    for i in range(n):
        base = {"psnr": rng.normal(23, 1), "ssim": rng.normal(0.6, 0.05),
                "hand_iou": rng.normal(0.5, 0.1), "hand_px_kcrop": rng.normal(10, 2)}
        for row, (shift, seconds) in rows.items():
            truth = {m: v + rng.normal(0, 0.01) for m, v in base.items()}
            truth["psnr"] += shift  # student-1 is clearly worse on PSNR; the rest tie
            out.append({"clip_id": f"c{i}", "row": row, "seconds": seconds, "truth": truth,
                        "teacher30": dict(truth)})
    return out


def test_the_fastest_row_within_the_best_interval_is_chosen(tmp_path):
    records = _records()
    tab = bench.table(records, ["teacher-1", "teacher-30", "student-1", "student-2"], "teacher-30")
    assert not tab["student-1"]["psnr"]["within_best"]  # fastest, but 2 dB worse: out
    assert tab["student-1"]["psnr"]["high"] < 0
    assert all(tab["teacher-1"][m]["within_best"] for m in bench.METRICS)
    assert bench.choose(tab) == "teacher-1"
    assert tab["teacher-30"]["psnr"]["vs_teacher30"] is None  # the reference itself
    bench.write(tmp_path, records, tab, "teacher-1", {"clips": 24})
    assert "**teacher-1** (chosen)" in (tmp_path / "table.md").read_text()
    assert json.loads((tmp_path / "summary.json").read_text())["chosen"] == "teacher-1"
    assert len((tmp_path / "per_clip.csv").read_text().splitlines()) == 1 + len(records)


def test_smoke_every_row_on_the_same_clip_with_a_micro_model():
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "model"))  # the model tests' factory
    from pipeline_factory import FakeStore, make_sample, perturb_model, tiny_pipeline

    from dtwm_model.inference.predictor import Predictor

    cfg, model, codec, text, stats = tiny_pipeline()
    perturb_model(model)
    predictor = Predictor(cfg, model.eval(), codec, text, stats)
    rows = bench.settings(predictor, [1], [1], paper=False, reference_steps=3)
    assert list(rows) == ["teacher-1", "teacher-3"]  # no student in this model: no student rows
    records = bench.measure(predictor, FakeStore([make_sample(3, hw=(64, 80))]), rows, 1, "teacher-3")
    assert [r["row"] for r in records] == list(rows)
    ref = next(r for r in records if r["row"] == "teacher-3")
    assert ref["teacher30"]["ssim"] == 1.0  # the reference against itself
    one = next(r for r in records if r["row"] == "teacher-1")
    assert one["teacher30"]["ssim"] < 1.0 and np.isfinite(one["truth"]["psnr"]) and one["seconds"] > 0

"""Per-clip score files: round trip, resume safety, selections."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dtwm_eval.scores import META_COLUMNS, ScoreTable, ScoreWriter, write_scores


def _row(clip, model="m", run="1", **metrics):
    return {"clip_id": clip, "split": "s", "model": model, "run": run, "frame_start": 13, "frame_stop": 49,
            "lpips_backbone": "none", **metrics}


def test_round_trip_keeps_values_and_nan(tmp_path):
    path = tmp_path / "s.csv"
    with ScoreWriter(path, ["psnr", "ssim"]) as w:
        w.write(_row("a/000", psnr=15.123456789012345, ssim=float("nan")))
        w.write(_row("a/001", psnr=float("inf"), ssim=0.5))
    t = ScoreTable.read([path])
    assert len(t) == 2
    r = t.rows[0]
    assert r["clip_id"] == "a/000" and r["run"] == "1" and r["psnr"] == 15.123456789012345
    assert math.isnan(r["ssim"]) and math.isinf(t.rows[1]["psnr"])
    assert list(r)[: len(META_COLUMNS)] == list(META_COLUMNS)


def test_resume_with_other_columns_is_refused(tmp_path):
    path = tmp_path / "s.csv"
    with ScoreWriter(path, ["psnr"]) as w:
        w.write(_row("a", psnr=1.0))
    with ScoreWriter(path, ["psnr"]) as w:  # same columns: appends
        w.write(_row("b", psnr=2.0))
    assert len(ScoreTable.read([path])) == 2
    with pytest.raises(ValueError, match="existing score file"):
        ScoreWriter(path, ["psnr", "ssim"])
    with ScoreWriter(path, ["psnr"]) as w, pytest.raises(ValueError, match="not in the file"):
        w.write(_row("c", psnr=1.0, lpips=0.3))


def test_selection_run_average_and_duplicates(tmp_path):
    rows = [_row("c1", run="1", lpips=0.4), _row("c1", run="2", lpips=0.6), _row("c2", run="1", lpips=0.2),
            _row("c2", run="2", lpips=np.nan), _row("c1", model="b", lpips=0.1)]
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    write_scores(a, rows)
    write_scores(b, [_row("c1", run="1", lpips=0.5)])  # a re-scored clip: the later file wins
    with pytest.warns(UserWarning, match="duplicate"):
        t = ScoreTable.read([a, b])
    assert t.models() == ["m", "b"] and t.runs("m") == ["1", "2"]
    assert t.per_clip("lpips", "m") == {"c1": pytest.approx(0.55), "c2": pytest.approx(0.2)}
    assert t.run_means("lpips", "m") == {"1": pytest.approx(0.35), "2": pytest.approx(0.6)}
    assert ("c2", "s", "m", "2") in t.scored()
    with pytest.raises(FileNotFoundError):
        ScoreTable.read([tmp_path / "missing.csv"])


def test_not_a_score_file(tmp_path):
    p = tmp_path / "x.csv"
    p.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="not a score file"):
        ScoreTable.read([p])


def test_split_lists_relabel_rows():
    rows = [{**_row(c, lpips=v), "split": "session_heldout"} for c, v in (("a", 0.1), ("b", 0.2), ("c", 0.3))]
    t = ScoreTable(rows).with_splits({"session_heldout_ood": ["c"], "session_heldout": ["a"]})
    assert t.splits() == ["session_heldout", "session_heldout_ood"]
    assert t.per_clip("lpips", "m", "session_heldout_ood") == {"c": 0.3}
    assert len(t.select(split="session_heldout")) == 3  # an existing split is left as it is

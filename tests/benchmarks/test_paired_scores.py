"""benchmarks/paired_scores.py: A - B over the clips both score, A's scores in the model column."""

from __future__ import annotations

import json

import numpy as np
import pytest

from benchmarks import default_vs_trivial as dvt
from benchmarks import paired_scores as bench


def _rows(shift: float, ids, seed=0):
    """Per clip the same scores in A and B (noise seeded by the clip), PSNR raised by ``shift``
    plus a little noise of the file's own."""
    rng = np.random.default_rng(seed)
    rows = []
    for c in ids:
        clip = np.random.default_rng(int(c[1:]))
        scores = {m: 10.0 + clip.normal() for m in dvt.METRICS}
        scores["psnr"] += shift + 0.01 * rng.normal()
        rows.append({"clip_id": c, "model": scores})
    return rows


def test_a_clear_gain_is_resolved_and_only_shared_clips_count(tmp_path, capsys):
    a = _rows(1.0, [f"c{i}" for i in range(20)], seed=1)
    b = _rows(0.0, [f"c{i}" for i in range(5, 25)], seed=2)
    table = bench.paired(a, b)
    assert table["psnr"]["n"] == 15 and table["psnr"]["model_better"]
    assert table["psnr"]["margin"] == pytest.approx(1.0, abs=0.02)
    assert table["ssim"]["margin"] == 0.0 and not table["ssim"]["model_better"]
    for name, rows in (("a.json", a), ("b.json", b)):
        (tmp_path / name).write_text(json.dumps(rows))
    assert bench.main([str(tmp_path / "a.json"), str(tmp_path / "b.json"), "--names", "touch", "vision"]) == 0
    assert "touch - vision" in capsys.readouterr().out
    with pytest.raises(ValueError, match="share no clip"):
        bench.paired(a[:2], b[-2:])

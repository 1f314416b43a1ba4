"""Diagnostics of the synthetic reproduction (benchmarks/synthetic_diagnostics.py)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import synthetic_diagnostics as diag  # noqa: E402
from dtwm_eval.scores import ScoreTable  # noqa: E402

CHANGE, STILL, RELEASE = diag.STRATA


def _contact(left, right):
    return np.stack([np.asarray(left, bool), np.asarray(right, bool)], axis=1)  # (F, 2)


def test_contact_strata_from_the_future_frames_only():
    on, off = [True] * 49, [False] * 49
    assert diag.contact_strata(_contact(on, off)) == {CHANGE: False, STILL: True, RELEASE: False}
    # a change inside the observation (frame 5) is not a change of the predicted window
    early = [i != 5 for i in range(49)]
    assert diag.contact_strata(_contact(early, off))[STILL]
    let_go = [i < 30 for i in range(49)]
    assert diag.contact_strata(_contact(let_go, off)) == {CHANGE: True, STILL: False,
                                                            RELEASE: True}
    grasp = [i > 20 for i in range(49)]  # onset, not a release
    assert diag.contact_strata(_contact(off, grasp)) == {CHANGE: True, STILL: False,
                                                           RELEASE: False}


def _rows(model, values):
    return [{"clip_id": f"c{i}", "split": "s", "model": model, "run": 1, "lpips": v}
            for i, v in enumerate(values)]


def test_stratum_gaps_pair_clips_within_each_stratum():
    control = [0.5, 0.5, 0.5, 0.3, 0.3, 0.3]
    dtwm = [0.4, 0.41, 0.39, 0.3, 0.3, 0.3]  # better only where the contact changes
    table = ScoreTable(_rows("control", control) + _rows("dtwm", dtwm))
    changes = {f"c{i}": diag.contact_strata(_contact([True] * 49,
                                                       [i < 3 and t < 30 for t in range(49)]))
               for i in range(6)}
    rows = {r["stratum"]: r for r in diag.stratum_gaps(table, "lpips", "s", changes)}
    assert rows[CHANGE]["n"] == 3 and rows[CHANGE]["diff"] == pytest.approx(0.1)
    assert rows[CHANGE]["low"] > 0
    assert rows[STILL]["n"] == 3 and rows[STILL]["diff"] == pytest.approx(0.0)
    assert rows[RELEASE]["n"] == 3
    md = "\n".join(diag.strata_markdown(list(rows.values()), "lpips", {}))
    assert "| contact state changes in the predicted window | 3 |" in md
    assert diag.stratum_gaps(table, "lpips", "s", changes, a="missing") == []


def test_paired_training_loss_uses_the_second_half_of_common_steps(tmp_path):
    import json

    def log(path, losses):
        path.write_text("".join(json.dumps({"step": s, "loss": v}) + "\n" for s, v in losses))
        return path

    a = log(tmp_path / "a.jsonl", [(25, 9.0), (50, 1.0), (75, 1.0), (100, 2.0)])
    b = log(tmp_path / "b.jsonl", [(25, 0.0), (50, 1.5), (75, 1.5), (100, 1.0), (125, 1.0)])
    r = diag.paired_training_loss(a, b)  # common steps 25-100; second half: 75, 100
    assert r["steps"] == [75, 100] and r["points"] == 2
    assert r["mean_a"] == pytest.approx(1.5) and r["mean_b"] == pytest.approx(1.25)
    assert r["diff"] == pytest.approx(0.25) and r["share_a_lower"] == pytest.approx(0.5)
    md = "\n".join(diag.loss_markdown({"x − dtwm, run 1": {**r, "run": 1}}))
    assert "| x − dtwm, run 1 | 1 | 75-100 | 1.5000 | 1.2500 | +0.2500 | 0.50 |" in md

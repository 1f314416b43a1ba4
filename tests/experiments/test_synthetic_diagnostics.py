"""Diagnostics of the synthetic reproduction (experiments/synthetic_reproduction/synthetic_diagnostics.py)."""

from __future__ import annotations

import pytest

from experiments.synthetic_reproduction import synthetic_diagnostics as diag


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


def test_usage_markdown_lists_each_run():
    md = "\n".join(diag.usage_markdown({"dtwm run 1": {"a": 1.0, "b": 3.0}, "empty run": {}}))
    assert "| dtwm run 1 | 2 | 2.0000 | 3.0000 |" in md and "empty run" not in md
    assert diag.usage_markdown({}) == []


def test_run_diagnostics_falls_back_to_the_committed_logs(tmp_path):
    import json

    logs = tmp_path / "training_logs"
    logs.mkdir()
    for name, loss in (("dtwm_run1", 1.0), ("control_run1", 1.5)):
        (logs / f"{name}.jsonl").write_text("".join(json.dumps({"step": s, "loss": loss}) + "\n"
                                                     for s in (10, 20)))
    doc, md = diag.run_diagnostics([("dtwm", 1), ("control", 1), ("vtwm", 1)],
                                   lambda v, r: tmp_path / "gone" / v, logs)
    assert doc["pathway_weight_norms"] == {}
    assert list(doc["training_loss_paired"]) == ["control − dtwm, run 1"]  # vtwm has no log
    assert doc["training_loss_paired"]["control − dtwm, run 1"]["diff"] == pytest.approx(0.5)
    assert any("| control − dtwm, run 1 | 1 |" in line for line in md)


def test_weight_norms_outlive_the_checkpoint(tmp_path):
    import shutil

    import torch
    from safetensors.torch import save_file

    ckpt, logs = tmp_path / "runs" / "dtwm", tmp_path / "training_logs"
    ckpt.mkdir(parents=True)
    save_file({"tactile.inject.proj.weight": torch.full((2, 2), 1.5), "blocks.0.w": torch.ones(3)},
              str(ckpt / "model.safetensors"))
    doc, _ = diag.run_diagnostics([("dtwm", 1)], lambda v, r: ckpt, logs)
    assert doc["pathway_weight_norms"] == {"dtwm run 1": {"inject.proj.weight": pytest.approx(3.0)}}
    shutil.rmtree(ckpt)  # a fresh machine: only the results folder is left
    again, md = diag.run_diagnostics([("dtwm", 1)], lambda v, r: ckpt, logs)
    assert again["pathway_weight_norms"] == doc["pathway_weight_norms"]
    assert "| dtwm run 1 | 1 | 3.0000 | 3.0000 |" in md

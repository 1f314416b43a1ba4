"""benchmarks/train_throughput.py in smoke mode: it runs and prints its fields."""

from __future__ import annotations

import json

from benchmarks import train_throughput as bench


def test_smoke_prints_every_field(tmp_path, capsys):
    assert bench.main(["--steps", "2", "--warmup", "0", "--episodes", "1", "--variants", "today,new,bf16",
                       "--batch", "1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for name in ("samples/s", "gain vs today", "data ms", "forward ms", "backward ms", "optimizer ms",
                 "| today |", "| new |", "| bf16 |"):
        assert name in out
    summary = json.loads((tmp_path / "summary.json").read_text())
    rows = {r["variant"]: r for r in summary["rows"]}
    assert set(rows) == {"today", "new", "bf16"} and rows["today"]["gain_vs_today"] == 1.0
    assert all(r["samples_per_s"] > 0 and r["step_ms"] >= r["forward_ms"] for r in rows.values())

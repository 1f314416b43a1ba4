"""Tables and figures from score rows whose means are known."""

from __future__ import annotations

import numpy as np
import pytest
from eval_factory import PAPER_RUNS

from dtwm_eval import tables, tables_quality
from dtwm_eval.report import write_report
from dtwm_eval.scores import ScoreTable
from dtwm_eval.table_render import to_latex, to_markdown
from dtwm_eval.tables import Context, TableSkipped, TableSpec, horizon_values, per_run_table


def test_per_run_table_reproduces_the_paper(score_rows):
    ctx = Context(ScoreTable(score_rows), TableSpec(run_splits={"heldout_episodes": "Held-out episodes"}))
    t = per_run_table(ctx)
    md, tex = to_markdown(t), to_latex(t)
    for v in PAPER_RUNS["vision_only"] + PAPER_RUNS["dtwm"]:
        assert f"{v:.4f}" in md
    assert f"{np.mean(PAPER_RUNS['vision_only']):.4f}" == "0.4905"
    assert f"{np.mean(PAPER_RUNS['dtwm']):.4f}" in md  # 0.4653 from the rounded runs (paper: 0.4654)
    assert "7 of 9" in md and r"\multicolumn{2}{c}{7 of 9}" in tex
    assert "random backbone" in md  # LPIPS computed with a random trunk is labelled as such


def test_main_runs_table_mean_std_and_paired_difference(score_rows):
    ctx = Context(ScoreTable(score_rows), TableSpec(run_splits={"heldout_episodes": "Held-out episodes"}))
    md = to_markdown(tables.main_runs_table(ctx))
    m = PAPER_RUNS["dtwm"]
    assert "0.4905 ± 0.0328" in md and f"**{np.mean(m):.4f} ± {np.std(m, ddof=1):.4f}**" in md
    assert "−0.0252" in md  # clip-paired difference, as in the paper's table


def test_horizon_blocks_follow_the_formula(score_rows):
    ctx = Context(ScoreTable(score_rows), TableSpec(run_splits={"heldout_episodes": "Held-out episodes"}))
    v = horizon_values(ctx, "heldout_episodes")
    cum = {b: m for _, b, _, m, _ in v["cumulative"]}
    assert sorted(cum) == [8, 16, 24, 36]
    assert cum[8] == pytest.approx(0.55 * 0.4654, abs=1e-4)
    a, b, _, m, _ = v["blocks"][3]
    assert (a, b) == (24, 36) and m == pytest.approx((36 * cum[36] - 24 * cum[24]) / 12)


def test_comparison_bolds_the_best_and_counts_undefined(score_rows):
    ctx = Context(ScoreTable(score_rows), TableSpec())
    md = to_markdown(tables.comparison_table(ctx))
    assert "ID (40 clips)" in md and "OOD (40 clips)" in md
    dtwm_line = next(line for line in md.splitlines() if line.startswith("| DTWM"))
    assert "**0.4700**" in dtwm_line
    assert "LPIPS_hand undefined" in md


def test_missing_models_skip_with_a_reason(score_rows):
    only = ScoreTable([r for r in score_rows if r["model"] == "dtwm"])
    with pytest.raises(TableSkipped, match="vision_only"):
        tables.main_runs_table(Context(only, TableSpec()))


def test_report_writes_every_table_and_figure(score_rows, tmp_path):
    report = write_report(ScoreTable(score_rows), TableSpec(), tmp_path)
    names = {p.name for p in report.written}
    for group in ("comparison", "tactile_input", "main_runs", "per_run", "horizon", "hand_behaviour", "sanity"):
        assert f"{group}.md" in names and f"{group}.tex" in names
    assert {"horizon.png", "radar.png", "tables.md"} <= names
    assert (tmp_path / "radar.png").read_bytes()[:4] == b"\x89PNG"
    tex = (tmp_path / "sanity.tex").read_text()
    assert r"\begin{tabular}" in tex and r"$\sigma$" in tex and r"\textbf{" in tex
    sanity = (tmp_path / "sanity.md").read_text()
    assert "higher on PSNR on 100% of the clips" in sanity
    assert report.skipped == {}


def test_hand_and_radar_tables(score_rows):
    ctx = Context(ScoreTable(score_rows), TableSpec())
    hand = to_markdown(tables_quality.hand_table(ctx))
    assert "silhouette IoU" in hand and "flow magnitude ratio" in hand
    radar = to_markdown(tables_quality.radar_table(ctx))
    assert "TouchWorld" in radar and "Vision-only" not in radar


def test_spec_from_json(tmp_path):
    p = tmp_path / "spec.json"
    p.write_text('{"method": "ours", "baseline": "ctrl", "labels": {"ours": "Ours"}}')
    spec = TableSpec.load(p)
    assert spec.label("ours") == "Ours" and spec.reconstruction == "ours_reconstruction"
    p.write_text('{"methd": "x"}')
    with pytest.raises(ValueError, match="spec.json: TableSpec: unknown field"):
        TableSpec.load(p)
    spec.to_json(p)
    assert TableSpec.load(p) == spec

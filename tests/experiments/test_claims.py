"""Claims in the paper's direction, seed-paired, on all clips and per stratum."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dtwm_eval import claims as cl
from dtwm_eval.scores import ScoreTable
from experiments.synthetic_reproduction import paper_claims as pc
from experiments.synthetic_reproduction.claims_report import claims_json, claims_markdown

# The seed paper lives in the project's shared folder beside the repository, not in the product.
PAPER = Path(__file__).resolve().parents[3] / "shared" / "seed" / "000_597abefe2de7f05b.txt"
N = 20
TOUCH = {f"c{i:02d}" for i in range(8)}  # clips 0-7: a release in chunk 1 or 2


def _rows(model: str, run: int, lpips: float, psnr: float, touch_gain: float = 0.0,
          seed: int = 0) -> list[dict]:
    noise = np.random.default_rng(seed).normal(0, 0.002, N)
    out = []
    for i in range(N):
        cid = f"c{i:02d}"
        v = lpips + noise[i] - (touch_gain if cid in TOUCH else 0.0)
        out.append({"clip_id": cid, "split": "s", "model": model, "run": str(run), "lpips": v,
                    "lpips_w16": v * 0.9, "psnr": psnr + noise[i], "hand_iou": 1 - v})
    return out


@pytest.fixture()
def table() -> ScoreTable:
    rows = []
    for r in (1, 2, 3):
        rows += _rows("control", r, 0.30 + 0.01 * r, 20.0, seed=r)
        rows += _rows("dtwm", r, 0.30 + 0.01 * r, 19.5, touch_gain=0.02, seed=10 + r)
    rows += _rows("contact_bit", 1, 0.25, 19.0, seed=30)  # trained once, on seed 1 only
    return ScoreTable(rows)


STRATA = {f"c{i:02d}": ("touch_relevant" if f"c{i:02d}" in TOUCH else "nothing_happens")
          for i in range(N)}


def _result(table, claim, subsets=("touch_relevant",)):
    return {r["subset"]: r for r in cl.check_claim(table, claim, cl.subsets_of(STRATA, subsets), "s")}


def test_the_psnr_row_tests_the_papers_direction(table):
    claim = next(c for c in pc.CONTROL if c.key == "control_psnr")
    assert (claim.a, claim.b, claim.better) == ("control", "dtwm", "higher")
    r = _result(table, claim)[cl.ALL]
    assert r["diff"] == pytest.approx(0.5, abs=0.01)
    assert r["verdict"] == "agrees with the paper"  # the control's higher PSNR is the paper's finding


def test_a_gain_only_on_touch_clips_shows_in_the_stratum(table):
    r = _result(table, pc.CONTROL[0], ("touch_relevant", "nothing_happens"))
    assert r["touch_relevant"]["diff"] == pytest.approx(-0.02, abs=0.003)
    assert r["touch_relevant"]["verdict"] == "agrees with the paper" and r["touch_relevant"]["n"] == 8
    assert r["nothing_happens"]["diff"] == pytest.approx(0.0, abs=0.003)
    assert r[cl.ALL]["n"] == N and r[cl.ALL]["runs"] == ["1", "2", "3"]


def test_a_worse_variant_contradicts_and_seeds_are_paired(table):
    bit = next(c for c in pc.INPUT if c.key == "input_bit_control")  # control better than contact_bit
    r = _result(table, bit)[cl.ALL]
    assert r["runs"] == ["1"]  # the control's runs 2 and 3 are left out
    assert r["diff"] == pytest.approx(0.31 - 0.25, abs=0.003)
    assert r["verdict"] == "contradicts the paper"
    missing = _result(table, next(c for c in pc.INPUT if c.key == "input_taxel"))
    assert missing[cl.ALL]["verdict"] == "not testable: no scores of taxel_contact"
    no_col = _result(table, next(c for c in pc.CONTROL if c.key == "control_track"))
    assert no_col[cl.ALL]["verdict"].startswith("not testable: no column hand_track_px")


def test_horizon_gap_growth(table):
    rows = {r["subset"]: r for r in cl.horizon_rows(table, pc.HORIZON, cl.subsets_of(STRATA, ("touch_relevant",)), "s")}
    # DTWM's gain on touch clips is 0.02 at every frame: w16 holds 0.9 of it, frames 17-36 the rest
    r = rows["touch_relevant"]
    assert r["mean_b"] == pytest.approx(0.018, abs=0.003)
    assert r["mean_a"] == pytest.approx((36 * 0.02 - 16 * 0.018) / 20, abs=0.003)
    assert r["verdict"] == "agrees with the paper"


def test_report_carries_every_quote_and_section(table):
    result = cl.analyse(table, pc.GROUPS, STRATA, "s", gap_group="DTWM beats the control",
                        gap_strata=("touch_relevant", "nothing_happens"))
    md = "\n".join(claims_markdown(result))
    for c in pc.ALL_CLAIMS:
        assert c.quote in md and c.section in md
    assert "touch_relevant: release or slip in chunk 1 or 2" in md
    assert "### DTWM − control per stratum" in md
    doc = claims_json(result)
    assert doc["groups"]["DTWM beats the control"][0]["quote"] == pc.SOURCES["lowest"][1]
    assert doc["strata_counts"] == {"touch_relevant": 8, "nothing_happens": 12}


@pytest.mark.skipif(not PAPER.is_file(), reason="the paper's source is not on this machine")
def test_quotes_are_verbatim_from_the_paper():
    text = " ".join(PAPER.read_text().split())
    for c in pc.ALL_CLAIMS:
        for part in c.quote.split(" [...] "):
            assert part in text, f"{c.key}: not in the paper: {part[:60]}"


def test_a_subset_of_fewer_than_two_paired_clips_is_not_testable(table):
    subsets = {cl.ALL: None, "one": {"c03"}, "none": set()}
    rows = {r["subset"]: r for r in cl.check_claim(table, pc.CONTROL[0], subsets, "s")}
    assert rows["one"]["verdict"] == "not testable: 1 paired clips"
    assert rows["none"]["verdict"] == "not testable: 0 paired clips"
    assert rows[cl.ALL]["n"] == N
    gaps = {r["subset"]: r for r in cl.horizon_rows(table, pc.HORIZON, subsets, "s")}
    assert gaps["one"]["verdict"] == "not testable: 1 paired clips" and gaps[cl.ALL]["n"] == N


def test_every_source_is_cited_and_every_claim_quotes_one():
    assert {(c.section, c.quote) for c in pc.ALL_CLAIMS} == set(pc.SOURCES.values())


def test_paired_runs_are_listed_in_number_order():
    rows = [row for r in (1, 2, 10, 9) for m in ("dtwm", "control")
            for row in _rows(m, r, 0.3, 20.0, seed=r)]
    _, runs = cl.seed_paired(ScoreTable(rows), "dtwm", "control")
    assert runs == ["1", "2", "9", "10"]

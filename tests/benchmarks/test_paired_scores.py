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


def _online(ks_by_episode: dict[str, list[int]], shift: float) -> list[dict]:
    rows = []
    for ep, ks in ks_by_episode.items():
        for k in ks:
            scores = {m: float(k % 7) for m in dvt.METRICS}  # the same world at nearby K
            scores["psnr"] += shift
            rows.append({"clip_id": f"{ep}@{k}", "model": scores})
    return rows


def test_online_rows_pair_by_nearest_k_within_the_tolerance_once_each():
    a = _online({"episode0": [100, 136, 172], "episode1": [100]}, shift=0.5)
    b = _online({"episode0": [101, 135, 180], "episode1": [99, 100]}, shift=0.0)
    pairs = bench.match_by_k(a, b, tolerance=3)
    got = sorted((x["clip_id"], y["clip_id"]) for x, y in pairs)
    # 172 has no partner within 3 frames (180 is 8 away); episode1@100 takes its exact twin, and
    # an episode never pairs with another's predictions
    assert got == [("episode0@100", "episode0@101"), ("episode0@136", "episode0@135"),
                   ("episode1@100", "episode1@100")]
    assert bench.paired(a, b, k_tolerance=0)["psnr"]["n"] == 1
    assert bench.paired(a, b, k_tolerance=3)["psnr"]["n"] == 3
    with pytest.raises(ValueError, match="online row"):
        bench.match_by_k([{"clip_id": "c1", "model": {}}], b, tolerance=3)


def test_episode_clustered_intervals_are_wider_when_an_episode_moves_together():
    rng = np.random.default_rng(0)
    rows = []
    for e in range(8):
        shift = rng.normal(0, 1.0)  # what every prediction of this episode shares
        for k in range(10):
            a = {m: 0.0 for m in dvt.METRICS}
            b = dict(a, psnr=-(0.5 + shift + 0.05 * rng.normal()))
            rows.append({"clip_id": f"episode{e}@{12 + 36 * k}", "model": a, "trivial": b})
    got = bench.clustered(rows)
    mean, lo, hi, n_ep = got["psnr"]
    flat = dvt.comparison(rows)["psnr"]
    assert n_ep == 8 and mean == pytest.approx(flat["margin"])
    assert (hi - lo) > 2 * (flat["high"] - flat["low"])  # 8 episodes, not 80 independent draws
    assert got["ssim"][:3] == (0.0, 0.0, 0.0)


def test_strata_keep_only_the_named_stratum_and_a_row_without_one_is_an_error(tmp_path, capsys):
    from dtwm_eval.strata import write_strata

    ids = [f"c{i}" for i in range(20)]
    a, b = _rows(1.0, ids, seed=1), _rows(0.0, ids, seed=2)
    for r in a[:10]:  # the first half gains nothing: only the stratum of the second half does
        r["model"]["psnr"] -= 1.0
    events = {c: False for c in ("release_chunk1", "release_chunk2", "slip_chunk1", "slip_chunk2",
                                 "contact_change", "slip_window")}
    table = {c: {**events, "stratum": "touch_relevant" if i >= 10 else "other"} for i, c in enumerate(ids)}
    strata = write_strata(tmp_path / "strata.csv", table)
    kept = bench.in_stratum(a, strata, "touch_relevant")
    assert [r["clip_id"] for r in kept] == ids[10:]
    assert bench.paired(kept, b)["psnr"]["margin"] == pytest.approx(1.0, abs=0.02)
    assert bench.paired(bench.in_stratum(a, strata, "other"), b)["psnr"]["margin"] == pytest.approx(0.0, abs=0.02)
    for name, rows in (("a.json", a), ("b.json", b)):
        (tmp_path / name).write_text(json.dumps(rows))
    assert bench.main([str(tmp_path / "a.json"), str(tmp_path / "b.json"), "--strata", str(strata)]) == 0
    assert "10 pairs" in capsys.readouterr().out
    with pytest.raises(ValueError, match="no stratum for 1 row"):
        bench.in_stratum(a + [{"clip_id": "c99", "model": {}}], strata, "other")
    with pytest.raises(ValueError, match="--stratum must be one of"):
        bench.in_stratum(a, strata, "touchy")


def test_runs_pool_apart_so_the_same_clip_id_of_two_seeds_is_two_clips(tmp_path, capsys):
    from dtwm_eval.strata import write_strata

    ids = ["episode0@12", "episode0@48", "episode1@12"]
    runs_a = [_rows(1.0, [f"c{i}" for i in range(3)], seed=s) for s in (1, 3)]
    runs_b = [_rows(0.0, [f"c{i}" for i in range(3)], seed=s) for s in (2, 4)]
    for run in runs_a + runs_b:  # both seeds name their predictions alike
        for r, cid in zip(run, ids):
            r["clip_id"] = cid
    pooled = bench.pooled(runs_a)
    assert [r["clip_id"] for r in pooled] == [f"{i}/{c}" for i in (0, 1) for c in ids]
    assert len(bench.pair_rows(pooled, bench.pooled(runs_b), k_tolerance=3)) == 6
    names = []
    for i, (a, b) in enumerate(zip(runs_a, runs_b)):
        for side, rows in (("a", a), ("b", b)):
            (tmp_path / f"{side}{i}.json").write_text(json.dumps(rows))
        table = {c: {"release_chunk1": False, "release_chunk2": False, "slip_chunk1": False,
                     "slip_chunk2": False, "contact_change": False, "slip_window": False,
                     "stratum": "touch_relevant" if c == ids[i] else "other"} for c in ids}
        names.append(str(write_strata(tmp_path / f"s{i}.csv", table)))
    a_arg = ",".join(str(tmp_path / f"a{i}.json") for i in (0, 1))
    b_arg = ",".join(str(tmp_path / f"b{i}.json") for i in (0, 1))
    assert bench.main([a_arg, b_arg, "--k-tolerance", "3", "--episodes"]) == 0
    assert "6 pairs" in capsys.readouterr().out
    assert bench.main([a_arg, b_arg, "--k-tolerance", "3", "--strata", ",".join(names)]) == 0
    assert "2 pairs" in capsys.readouterr().out  # one stratum row from each seed
    with pytest.raises(SystemExit):
        bench.main([a_arg, str(tmp_path / "b0.json")])

"""benchmarks/touch_strata.py: the stratum of each scored window, from the corpus its seed makes."""

from __future__ import annotations

import json

import pytest

from benchmarks import touch_strata as bench
from dtwm_data import keys


def test_rows_name_their_window_offline_and_online():
    ids = ["Home/cook/a", "Office/type/b"]
    assert bench.window_of("Office/type/b/002", False, ids) == (1, 2 * keys.CLIP_FRAMES)
    assert bench.window_of("episode3@40", True, ids) == (3, 40 - keys.OBSERVED_K)
    with pytest.raises(ValueError, match="no episode 'Home/cook/z'"):
        bench.window_of("Home/cook/z/000", False, ids)
    with pytest.raises(ValueError, match="not an online row"):
        bench.window_of("Home/cook/a/000", True, ids)


def test_offline_strata_are_the_clip_caches_and_online_rows_read_their_own_frames(tmp_path):
    """Made again without video, the corpus's pressure gives each clip the stratum the clip cache
    gives it; an online row at K reads frames K-12..K+36 of its episode."""
    from dtwm_data.clips import build_clip_cache
    from dtwm_data.synth import SynthConfig, synthesize_corpus
    from dtwm_eval.strata import clip_cache_strata, pressure_strata

    config = SynthConfig(episodes=2, seed=7, frames=(150, 150))
    synthesize_corpus(tmp_path / "corpus", config=config)
    build_clip_cache(tmp_path / "corpus", tmp_path / "clips", progress=False)
    ids, pressure = bench.corpus_pressure(7, 2, 150)
    clip_ids = [f"{e}/{i:03d}" for e in ids for i in range(3)]
    rows = [{"clip_id": c} for c in clip_ids]
    assert bench.strata(rows, ids, pressure, online=False) == clip_cache_strata(tmp_path / "clips", clip_ids)
    got = bench.strata([{"clip_id": "episode1@60"}], ids, pressure, online=True)["episode1@60"]
    assert got == pressure_strata(pressure[1][48:97])
    with pytest.raises(ValueError, match="outside the corpus"):
        bench.strata([{"clip_id": "episode1@140"}], ids, pressure, online=True)


def test_the_command_writes_a_strata_file_for_every_row(tmp_path, capsys):
    from dtwm_eval.strata import read_strata

    rows = [{"clip_id": f"episode0@{k}", "model": {}} for k in (12, 30, 77)]
    (tmp_path / "online.json").write_text(json.dumps(rows))
    out = tmp_path / "strata.csv"
    assert bench.main([str(tmp_path / "online.json"), "--seed", "3", "--episodes", "1", "--frames", "120",
                       "--online", "--out", str(out)]) == 0
    assert sorted(read_strata(out)) == sorted(r["clip_id"] for r in rows)
    assert "3 rows" in capsys.readouterr().out

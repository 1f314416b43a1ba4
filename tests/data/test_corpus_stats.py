"""``dtwm_data.corpus_stats``: the library behind ``dtwm stats`` (and ``train_default``)."""

from __future__ import annotations

import json

import pytest

from dtwm_data import keys
from dtwm_data.channels import ChannelStats
from dtwm_data.corpus_stats import clip_source, select_clips, stats_from_clips


def test_stats_from_clips_writes_what_the_command_writes(synth_episode_clips, tmp_path):
    from dtwm_ros.cli import main

    assert main(["stats", "--clips", str(synth_episode_clips), "--out", str(tmp_path / "cli"), "--split", "all",
                 "--n-boot", "50", "--no-progress"]) == 0
    result = stats_from_clips(synth_episode_clips, tmp_path / "lib", n_boot=50, progress=False)
    n = len(clip_source(synth_episode_clips)[0])
    assert n > 0 and result.channel_stats.count["left"] == n * keys.CLIP_FRAMES
    for name in (keys.CHANNEL_STATS_FILE, keys.CONTACT_TABLE_JSON):
        assert json.loads((tmp_path / "lib" / name).read_text()) == \
            json.loads((tmp_path / "cli" / name).read_text()), name
    loaded = ChannelStats.load(tmp_path / "lib" / keys.CHANNEL_STATS_FILE)
    assert loaded.count == result.channel_stats.count
    assert (result.release_error is None) == bool(result.release_predictors)


def test_select_clips_is_a_seeded_ordered_subset():
    ids = [f"e/{i:03d}" for i in range(10)]
    sub = select_clips(ids, 4, seed=0)
    assert len(sub) == 4 and sub == sorted(sub) and set(sub) <= set(ids)
    assert select_clips(ids, None, 0) == ids and select_clips(ids, 20, 0) == ids


def test_an_unknown_split_is_named(synth_episode_clips):
    with pytest.raises(ValueError, match="unknown split 'nonsense'"):
        clip_source(synth_episode_clips, "nonsense")

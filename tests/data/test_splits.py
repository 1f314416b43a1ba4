"""Split logic on hand-made episode metadata: sessions, holdout, training-episode clips, tiers."""

from __future__ import annotations

import json
from datetime import datetime, timedelta

import pytest

from dtwm_data import keys
from dtwm_data.splits import (
    EpisodeRecord,
    SplitConfig,
    TaskTiers,
    episodes_from_manifest,
    find_sessions,
    load_task_tiers,
    make_splits,
    read_split,
    write_splits,
)

T0 = datetime(2024, 5, 1, 10, 0, 0)


def ep(scene, task, seconds, n_clips, name=None):
    name = name or (T0 + timedelta(seconds=seconds)).strftime("%Y%m%d_%H%M%S_000")
    eid = f"{scene}/{task}/{name}"
    return EpisodeRecord(eid, scene, task, T0 + timedelta(seconds=seconds),
                         tuple(f"{eid}/{k:03d}" for k in range(n_clips)))


def corpus():
    """Home: 6 tasks x 3 sessions x 2 episodes; Office: 2 tasks x 2 sessions; lengths 1..8 clips."""
    eps = []
    for t in range(6):
        for s in range(3):
            for e in range(2):
                eps.append(ep("Home", f"task_{t}", 10_000 * s + 100 * e, 1 + (t + s + e) % 8))
    for t in range(2):
        for s in range(2):
            eps.append(ep("Office", f"desk_{t}", 10_000 * s, 6))
    return eps


def test_sessions_chain_with_inclusive_300s_edge():
    eps = [ep("Home", "a", 0, 1), ep("Home", "a", 300, 1), ep("Home", "a", 600, 1),  # chained
           ep("Home", "a", 900.001, 1),  # 300.001 s after the previous one: new session
           ep("Home", "b", 100, 1),  # same time, other task: own session
           ep("Office", "a", 150, 1)]  # same task, other scene: own session
    sessions = find_sessions(eps)
    members = sorted(sorted(v) for v in sessions.values())
    ids = [e.episode for e in eps]
    assert sorted(ids[:3]) in members  # A-C is 600 s but chained through B
    assert [ids[3]] in members and [ids[4]] in members and [ids[5]] in members
    assert len(sessions) == 4
    # a slightly smaller gap breaks the exact-300 s link
    assert len(find_sessions(eps, gap_s=299.999)) == 6


def test_splits_are_deterministic_and_seeded():
    eps = corpus()
    a = make_splits(eps, SplitConfig(seed=3))
    b = make_splits(list(reversed(eps)), SplitConfig(seed=3))
    assert a.lists == b.lists and a.heldout_sessions == b.heldout_sessions
    others = {tuple(make_splits(eps, SplitConfig(seed=s)).heldout_sessions) for s in range(6)}
    assert len(others) > 1  # the seed really chooses


def test_session_holdout_removes_whole_sessions():
    eps = corpus()
    res = make_splits(eps, SplitConfig(seed=1, heldout_sessions=4, training_episode_count=0))
    by_id = {e.episode: e for e in eps}
    assert len(res.heldout_sessions) == 4
    assert all(by_id[e].scene == "Home" for e in res.eval_episodes)
    train = set(res.lists[keys.SPLIT_TRAIN])
    for sid in res.heldout_sessions:
        for e in res.sessions[sid]:
            assert not train & set(by_id[e].clip_ids), f"{e} shares held-out session {sid}"
            assert set(by_id[e].clip_ids) <= set(res.lists["session_heldout_all"])
    # held-out-episode split: the first clip of each evaluation episode, one per session
    assert res.lists[keys.SPLIT_HELDOUT_EPISODES] == sorted(by_id[e].clip_ids[0] for e in res.eval_episodes)
    assert len(res.eval_episodes) == 4
    # every clip lands in exactly one of train / training_episodes / discarded / held out
    parts = [keys.SPLIT_TRAIN, keys.SPLIT_TRAINING_EPISODES, "discarded", "session_heldout_all"]
    seen = [c for p in parts for c in res.lists[p]]
    assert sorted(seen) == sorted(c for e in eps for c in e.clip_ids)


def test_training_episode_split_leaves_a_gap_clip():
    eps = corpus()
    res = make_splits(eps, SplitConfig(seed=0, heldout_sessions=2, training_episode_count=5))
    by_id = {e.episode: e for e in eps}
    assert len(res.training_episodes) == 5
    te, disc, train = (set(res.lists[n]) for n in (keys.SPLIT_TRAINING_EPISODES, "discarded", keys.SPLIT_TRAIN))
    for e in res.training_episodes:
        clips = by_id[e].clip_ids
        assert len(clips) >= 4  # long: >= 1 training + 1 gap + 2 evaluation clips
        assert set(clips[-2:]) <= te and clips[-3] in disc and set(clips[:-3]) <= train
    assert len(te) == 10 and len(disc) == 5
    # short episodes are never chosen, even when more are requested than are long
    res = make_splits(eps, SplitConfig(seed=0, heldout_sessions=2, training_episode_count=10_000))
    assert all(len(by_id[e].clip_ids) >= 4 for e in res.training_episodes)


def test_explicit_episode_list_and_fraction():
    eps = corpus()
    chosen = (eps[0].episode, eps[7].episode)
    res = make_splits(eps, SplitConfig(heldout_episodes=chosen))
    assert tuple(res.eval_episodes) == tuple(sorted(chosen))
    assert set(res.lists[keys.SPLIT_HELDOUT_EPISODES]) == {eps[0].clip_ids[0], eps[7].clip_ids[0]}
    with pytest.raises(ValueError, match="not in the clip cache"):
        make_splits(eps, SplitConfig(heldout_episodes=("Home/nope/x",)))
    # 18 Home sessions, a third of them held out
    assert len(make_splits(eps, SplitConfig(heldout_fraction=1 / 3)).heldout_sessions) == 6
    with pytest.raises(ValueError, match="no session in scenes"):
        make_splits(eps, SplitConfig(heldout_scenes=("Retail",)))


def test_session_heldout_subsample_is_a_seeded_subset():
    eps = corpus()
    cfg = SplitConfig(seed=2, heldout_sessions=6, session_heldout_max_clips=5)
    a, b = make_splits(eps, cfg), make_splits(eps, cfg)
    sub = a.lists[keys.SPLIT_SESSION_HELDOUT]
    assert len(sub) == 5 and sub == b.lists[keys.SPLIT_SESSION_HELDOUT]
    assert set(sub) <= set(a.lists["session_heldout_all"])


def test_tiers_from_json_and_csv(tmp_path):
    eps = corpus()
    held = make_splits(eps, SplitConfig(seed=0, heldout_sessions=18))  # all Home sessions
    home_tasks = sorted({e.task for e in eps if e.scene == "Home"})
    mapping = {home_tasks[0]: "ood", home_tasks[1]: "near_duplicate", home_tasks[2]: "related"}
    (tmp_path / "t.json").write_text(json.dumps({"tiers": mapping}))
    (tmp_path / "t.csv").write_text("task,tier\n" + "".join(f"{k},{v}\n" for k, v in mapping.items()))
    for f in ("t.json", "t.csv"):
        tiers = load_task_tiers(tmp_path / f)
        res = make_splits(eps, held.config, tiers)
        assert res.task_tier == mapping  # no Home task occurs in training here
        assert res.unknown_tasks == home_tasks[3:]
        ood = res.lists[f"{keys.SPLIT_SESSION_HELDOUT}_ood"]
        assert ood and all(c.split("/")[1] == home_tasks[0] for c in ood)
        ids = set(res.lists[f"{keys.SPLIT_SESSION_HELDOUT}_id"])
        assert {c.split("/")[1] for c in ids} == set(home_tasks[1:3])
    with pytest.raises(ValueError, match="tiers must be one of"):
        TaskTiers({"x": "similar"})


def test_task_in_training_counts_as_same_and_names_are_normalised():
    eps = [ep("Home", "pick_up_toothpaste", 0, 2), ep("Home", "pick_up_toothpaste", 5000, 2),
           ep("Home", "Push-A-Cart", 9000, 2)]
    res = make_splits(eps, SplitConfig(heldout_episodes=(eps[0].episode, eps[2].episode)),
                      TaskTiers({"push a cart": "ood"}))
    assert res.task_tier == {"pick_up_toothpaste": "same", "Push-A-Cart": "ood"}
    assert res.unknown_tasks == []


def test_default_tier_file_loads():
    tiers = load_task_tiers()
    assert tiers.tier("push_a_cart") == "ood" and tiers.tier("use a thermometer") == "ood"
    assert set(tiers.mapping.values()) <= set(keys.TASK_TIERS)


def test_write_and_read_plain_lists(tmp_path):
    res = make_splits(corpus(), SplitConfig(seed=5))
    out = write_splits(res, tmp_path)
    text = (out / f"{keys.SPLIT_TRAIN}.txt").read_text()
    assert text.splitlines() == res.lists[keys.SPLIT_TRAIN] and text.endswith("\n")
    assert read_split(tmp_path, keys.SPLIT_HELDOUT_EPISODES) == res.lists[keys.SPLIT_HELDOUT_EPISODES]
    summary = json.loads((out / keys.SPLIT_SUMMARY).read_text())
    assert summary["counts"][keys.SPLIT_TRAIN] == len(res.lists[keys.SPLIT_TRAIN])
    with pytest.raises(FileNotFoundError, match="dtwm splits"):
        read_split(tmp_path, "nope")


def test_episodes_from_manifest_orders_clips():
    manifest = {
        "episodes": [{"episode": "Home/a/x", "scene": "Home", "task": "a",
                      "start_time": "2024-05-01T10:00:00.250"}],
        "clips": [{"id": "Home/a/x/001", "episode": "Home/a/x", "start_frame": 49},
                  {"id": "Home/a/x/000", "episode": "Home/a/x", "start_frame": 0}],
    }
    (rec,) = episodes_from_manifest(manifest)
    assert rec.clip_ids == ("Home/a/x/000", "Home/a/x/001")
    assert rec.start_time == datetime(2024, 5, 1, 10, 0, 0, 250_000)

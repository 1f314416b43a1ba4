"""Clip planner and clip cache: counts, contiguity, round trip, skipped episodes, resume, CLI."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from episode_factory import rewrite_npz, write_episode

from dtwm_data import keys
from dtwm_data.clips import ClipConfig, ClipError, ClipStore, build_clip_cache, plan_clips, read_manifest
from dtwm_data.episode import read_episode
from dtwm_data.joints import fill_gaps, fill_until
from dtwm_data.skeleton import Pinhole, hand_centroids, region_positions, render_skeletons

GOOD = {"20240501_101500_250": 110, "20240501_103000_000": 49}  # 2 clips (+12 tail), 1 clip


def test_plan_clips_counts():
    assert plan_clips(48) == [] and plan_clips(0) == []
    assert plan_clips(49) == [0]
    assert plan_clips(97) == [0] and plan_clips(98) == [0, 49]
    starts = plan_clips(1133)
    assert len(starts) == 1133 // 49 and np.all(np.diff(starts) == keys.CLIP_FRAMES)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    root = tmp_path_factory.mktemp("corpus")
    for name, n in GOOD.items():
        write_episode(root, name=name, num_frames=n, missing_hands={10: "null", 11: "nan", 12: "zero"})
    write_episode(root, name="20240501_110000_000", num_frames=30)  # shorter than one clip
    write_episode(root, name="20240501_111000_000", num_frames=60, wilor=False)  # missing wilor
    write_episode(root, name="20240501_112000_000", num_frames=60, video_frames=55)  # mismatch
    nan = write_episode(root, name="20240501_113000_000", num_frames=60)
    rewrite_npz(nan, **{keys.KEY_GRID["left"]: np.full((60, 21, 21), np.nan, np.float32)})
    trunc = write_episode(root, name="20240501_114000_000", num_frames=60)
    data = (trunc / keys.CHEST_VIDEO).read_bytes()
    (trunc / keys.CHEST_VIDEO).write_bytes(data[: len(data) // 3])  # truncated video
    out = tmp_path_factory.mktemp("cache")
    report = build_clip_cache(root, out, progress=False)
    return root, out, report


def test_manifest_lists_clips_and_skipped_episodes(cache):
    root, out, report = cache
    manifest = read_manifest(out)
    assert report.num_clips == manifest["num_clips"] == 3 and report.num_episodes == 2
    reasons = {s["episode"].rsplit("/", 1)[-1]: s["reason"] for s in manifest["skipped"]}
    assert set(reasons) == {"20240501_110000_000", "20240501_111000_000", "20240501_112000_000",
                            "20240501_113000_000", "20240501_114000_000"}
    assert "shorter than one 49-frame clip" in reasons["20240501_110000_000"]
    assert keys.WILOR_HANDS in reasons["20240501_111000_000"]
    assert keys.CHEST_VIDEO in reasons["20240501_112000_000"]
    assert "NaN-only" in reasons["20240501_113000_000"]
    assert keys.CHEST_VIDEO in reasons["20240501_114000_000"]
    for name, reason in reasons.items():
        assert name in reason  # names the episode
    clip = manifest["clips"][1]
    assert clip["id"] == "Home/open_a_spray_can/20240501_101500_250/001" and clip["start_frame"] == 49
    assert clip["instruction"] == keys.instruction_for_task("open_a_spray_can")
    assert {e["episode"]: e["num_clips"] for e in manifest["episodes"]} == {
        f"Home/open_a_spray_can/{k}": n // 49 for k, n in GOOD.items()}


def test_clips_are_contiguous(cache):
    _, out, _ = cache
    store = ClipStore(out)
    ep = "Home/open_a_spray_can/20240501_101500_250"
    a, b = (store.load(f"{ep}/{k:03d}", video=False) for k in (0, 1))
    assert (a.start_frame, b.start_frame) == (0, 49)
    ts = np.concatenate([a.timestamps, b.timestamps])
    np.testing.assert_allclose(np.diff(ts), 1 / keys.FPS, atol=1e-5)  # no gap, no overlap


def test_cache_round_trip(cache):
    root, out, _ = cache
    store = ClipStore(out)
    ep = read_episode(root / "Home/open_a_spray_can/20240501_101500_250")
    whole, whole_valid = fill_gaps(ep.joints, ep.joints_valid)
    assert whole_valid[10:13, 1].all() and not ep.joints_valid[10:13, 1].any()
    cam = Pinhole.wilor_default(width=ep.video_hw[1], height=ep.video_hw[0])
    hw = (keys.CACHE_H, keys.CACHE_W)
    for k in range(2):
        s = store[f"{ep.episode_id}/{k:03d}"]
        sl = slice(49 * k, 49 * (k + 1))
        # frames 0..K filled causally (the node's rule), the later ones from the whole episode
        joints, valid = whole.copy(), whole_valid.copy()
        joints[sl.start:sl.start + 13], valid[sl.start:sl.start + 13] = fill_until(
            ep.joints, ep.joints_valid, sl.start, sl.start + 12)
        assert s.video.shape == (49, keys.CACHE_H, keys.CACHE_W, 3) and s.video.dtype == np.uint8
        assert s.pressure.dtype == np.float16 and s.pressure.shape == (49, 2, 21, 21)
        np.testing.assert_array_equal(s.pressure, np.nan_to_num(ep.pressure[sl]).astype(np.float16))
        assert not s.pressure[:, ~s.onhand].any()  # off-hand cells are 0
        assert s.onhand.shape == (2, 21, 21) and s.onhand.sum() == 2 * keys.ONHAND_CELLS
        np.testing.assert_array_equal(s.joints, joints[sl])
        np.testing.assert_array_equal(s.joints_valid, valid[sl])
        np.testing.assert_array_equal(s.timestamps, ep.ts[sl])
        cen, cval = hand_centroids(render_skeletons(joints[sl], valid[sl], cam, hw))
        np.testing.assert_array_equal(s.centroids, cen)
        np.testing.assert_array_equal(s.centroid_valid, cval)
        assert s.centroid_valid.any()
        np.testing.assert_array_equal(s.regions, region_positions(joints[sl], valid[sl], cam, hw))
        src = np.stack([cv2.resize(f, hw[::-1], interpolation=cv2.INTER_AREA)
                        for f in ep.read_frames(sl.start, sl.stop)])
        err = np.abs(s.video.astype(np.int16) - src.astype(np.int16))
        assert err.mean() < 4.0, f"clip {k}: video differs from the source by {err.mean():.2f}"
        assert s.instruction == keys.instruction_for_task(ep.task) and s.episode == ep.episode_id
    # The gap 10..12 reaches frame K = 12 of clip 0: online the hand is not there yet, so the
    # cache must not fill it from the detection at frame 13 (issue #25), while the whole-episode
    # fill would.
    first = store[f"{ep.episode_id}/000"]
    assert not first.joints_valid[10:13, 1].any() and np.isnan(first.joints[10:13, 1]).all()
    assert first.joints_valid[13:, 1].all() == whole_valid[13:49, 1].all()


def test_rerun_reuses_episodes_and_overwrite_rewrites(cache):
    root, out, _ = cache
    video = out / keys.CLIP_DIR / "Home/open_a_spray_can/20240501_103000_000/000" / keys.CLIP_VIDEO
    before = video.stat().st_mtime_ns
    again = build_clip_cache(root, out, progress=False)
    assert again.reused_episodes == 2 and again.written_clips == 0 and again.num_clips == 3
    assert video.stat().st_mtime_ns == before
    other = out.parent / (out.name + "_other")
    cfg = ClipConfig(max_gap=0)  # another config: a new cache, nothing reused
    assert build_clip_cache(root, other, cfg, progress=False).written_clips == 3
    assert build_clip_cache(root, other, cfg, overwrite=True, progress=False).reused_episodes == 0


def test_store_errors_name_the_clip(cache, tmp_path):
    _, out, _ = cache
    store = ClipStore(out)
    with pytest.raises(KeyError, match="not in"):
        store.load("Home/x/y/000")
    with pytest.raises(FileNotFoundError, match="dtwm clips"):
        ClipStore(tmp_path)
    # a copy of the cache with one damaged clip
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    cid = store.clip_ids[0]
    (copy / keys.CLIP_DIR / cid / keys.CLIP_ARRAYS).write_bytes(b"not a zip")
    with pytest.raises(ClipError, match=f"{cid}.*arrays.npz"):
        ClipStore(copy).load(cid)
    (copy / keys.CLIP_DIR / cid / keys.CLIP_VIDEO).unlink()
    with pytest.raises(ClipError, match="video.mp4: file is missing"):
        ClipStore(copy).read_video(cid)


def test_cli_clips_then_splits(cache, tmp_path, capsys):
    from dtwm_ros.cli import main

    root, _, _ = cache
    out = tmp_path / "cli"
    assert main(["clips", "--corpus", str(root), "--out", str(out), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "3 clips from 2 episodes" in text and "clips/s" in text and "5 skipped" in text
    assert main(["splits", "--clips", str(out)]) == 0
    text = capsys.readouterr().out
    assert "2 sessions, 1 held out" in text
    store = ClipStore(out)
    train, held = store.split(keys.SPLIT_TRAIN), store.split(keys.SPLIT_SESSION_HELDOUT)
    assert train and held and not set(train) & set(held)
    assert sorted(train + held) == sorted(store.clip_ids)  # no long episode: nothing else
    summary = json.loads((out / keys.SPLITS_DIR / keys.SPLIT_SUMMARY).read_text())
    # the held-out task also occurs in training: "same", without a tier-file entry
    assert summary["task_tier"] == {"open_a_spray_can": "same"} and summary["unknown_tasks"] == []


def test_cli_stats_on_a_clip_cache_without_releases(cache, tmp_path, capsys):
    """Degenerate content (always in contact, no release): the command still writes the
    channel statistics and the table, and says why no predictor was fitted."""
    from dtwm_ros.cli import main

    _, out, _ = cache
    res = tmp_path / "stats"
    assert main(["stats", "--clips", str(out), "--out", str(res), "--split", "all",
                 "--n-boot", "20", "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "analysing 3 clips" in text and "release predictor not fitted" in text
    from dtwm_data.channels import ChannelStats

    assert ChannelStats.load(res / keys.CHANNEL_STATS_FILE).count["right"] == 3 * 49
    assert (res / keys.CONTACT_TABLE_MD).read_text().count("\n") > 10


def test_parallel_workers_write_the_same_cache(cache, tmp_path):
    root, out, _ = cache
    par = build_clip_cache(root, tmp_path / "par", workers=2, progress=False)
    serial, parallel = read_manifest(out), read_manifest(tmp_path / "par")
    assert parallel["clips"] == serial["clips"] and parallel["skipped"] == serial["skipped"]
    assert par.written_clips == 3
    a, b = ClipStore(out), ClipStore(tmp_path / "par")
    for cid in a.clip_ids:
        np.testing.assert_array_equal(a.arrays(cid)[keys.CLIP_KEY_PRESSURE], b.arrays(cid)[keys.CLIP_KEY_PRESSURE])


def test_synthetic_episode_centroids_sit_on_the_hands(tmp_path):
    """On a synthetic episode (640x480 video, WiLoR-style joints), the centroids recovered from the
    skeleton rendered at cache resolution lie near the projected palm of the same frame."""
    from dtwm_data.synth import SynthConfig, synthesize_corpus

    # one clip's worth (the shortest episode the synthesizer writes): the test reads the first
    # clip only, and caching the shared 150-400-frame synth_episode cost ~5 CPU-s
    (episode,) = synthesize_corpus(tmp_path / "egotouch", config=SynthConfig(
        episodes=1, seed=0, frames=(keys.CLIP_FRAMES, keys.CLIP_FRAMES)))
    rep = build_clip_cache(tmp_path / "egotouch", tmp_path / "cache", progress=False)
    assert rep.num_clips == 1 and not rep.skipped
    store = ClipStore(tmp_path / "cache")
    s = store[0]
    assert s.video.shape == (49, keys.CACHE_H, keys.CACHE_W, 3)
    both = s.joints_valid & s.centroid_valid
    assert both.sum() >= 0.8 * s.joints_valid.sum() > 0
    palm = s.regions[..., 5, :]  # (49, 2, 3) x_px, y_px, valid
    ok = both & (palm[..., 2] > 0)
    cen_px = s.centroids * np.array([keys.CACHE_H, keys.CACHE_W])  # (y, x) pixels
    dist = np.hypot(cen_px[..., 0] - palm[..., 1], cen_px[..., 1] - palm[..., 0])[ok]
    assert np.median(dist) < 0.05 * keys.CACHE_W, np.median(dist)  # ~5-10 px measured

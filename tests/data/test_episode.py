"""EgoTouch episode reader on tiny hand-written episodes, good and malformed."""

from __future__ import annotations

import json
import pickle
from datetime import datetime

import numpy as np
import pytest
from episode_factory import BLUE, RED, frame_green, raw_to_grid, rewrite_npz, write_episode

from dtwm_data import channels, keys
from dtwm_data.episode import Episode, EpisodeError, find_episodes, iter_episodes, parse_episode_path, read_episode


def _expect_error(ep, file, *fragments, **kwargs):
    """read_episode(ep) must raise an EpisodeError naming the episode, ``file`` and fragments."""
    with pytest.raises(EpisodeError) as info:
        read_episode(ep, **kwargs)
    err = info.value
    msg = str(err)
    assert str(ep) in msg and file in msg and err.file == file and err.episode == ep
    for frag in fragments:
        assert frag in msg, (frag, msg)
    return err


# -------------------------------------------------------------------------- good episode
def test_read_good_episode(tmp_path):
    ep = write_episode(tmp_path, num_frames=9, missing_hands={3: "null", 4: "nan", 5: "zero"})
    e = read_episode(ep)
    assert isinstance(e, Episode)
    assert (e.scene, e.task, e.num_frames, e.name) == ("Home", "open_a_spray_can", 9, ep.name)
    assert e.start_time == datetime(2024, 5, 1, 10, 15, 0, 250000)
    assert e.episode_id == "Home/open_a_spray_can/20240501_101500_250"
    assert e.instruction == keys.instruction_for_task("open_a_spray_can")
    assert e.ts.dtype == np.float64 and np.allclose(np.diff(e.ts), 1 / 30)
    assert e.pressure.shape == (9, 2, 21, 21) and e.pressure.dtype == np.float32
    assert e.raw.shape == (9, 2, 256) and e.raw.dtype == np.int16
    for i, h in enumerate(keys.HANDS):
        onhand = channels.layout(h).onhand
        assert np.all(np.isnan(e.pressure[:, i][:, ~onhand]))
        np.testing.assert_allclose(e.pressure[:, i], raw_to_grid(e.raw[:, i].astype(int), h))
    assert e.joints.shape == (9, 2, 21, 3) and e.joints_valid.dtype == bool
    assert e.joints_valid[:, 0].all()
    assert e.joints_valid[:, 1].tolist() == [True] * 3 + [False] * 3 + [True] * 3
    assert np.all(np.isnan(e.joints[3:6, 1]))
    assert e.quat.shape == (9, 2, 4) and np.all(e.quat[:, 0, 0] == 1)
    assert e.grid_meta[keys.KEY_TACTILE_MAX] == 51.0 and e.grid_meta[keys.KEY_NUM_FRAMES] == 9
    assert e.video_hw == (48, 64) and e.notes == []


def test_read_frames_rgb_and_seek(tmp_path):
    e = read_episode(write_episode(tmp_path, num_frames=14))
    frames = e.read_frames()
    assert frames.shape == (14, 48, 64, 3) and frames.dtype == np.uint8
    mean = frames.reshape(14, -1, 3).mean(axis=1)
    np.testing.assert_allclose(mean[:, 0], RED, atol=6)  # RGB order, not OpenCV's BGR
    np.testing.assert_allclose(mean[:, 2], BLUE, atol=6)
    np.testing.assert_allclose(mean[:, 1], [frame_green(i) for i in range(14)], atol=6)
    np.testing.assert_array_equal(e.read_frames(9, 13), frames[9:13])
    np.testing.assert_array_equal(e.read_frames(9, 13, seek=False), frames[9:13])
    assert e.read_frames(4, 4).shape == (0, 48, 64, 3)
    assert sum(1 for _ in e.iter_frames(10)) == 4
    assert e.count_frames() == 14
    with pytest.raises(ValueError, match="outside"):
        e.read_frames(3, 15)


def test_tolerated_variants(tmp_path):
    ep = write_episode(tmp_path, wilor_as_list=True, drop_quat_rows=(2, 5))
    rewrite_npz(ep, **{keys.KEY_GRID_SIZE: None, keys.KEY_NUM_FRAMES: None,
                       "tactile_max_left": np.array(40.0)})
    (ep / "masks_left_hand.npz").write_bytes(b"unused")  # a masks variant: never read
    e = read_episode(ep)
    assert e.joints_valid.all()
    assert np.all(np.isnan(e.quat[[2, 5]])) and np.all(np.isfinite(e.quat[[0, 1, 3]]))
    assert e.grid_meta["tactile_max_left"] == 40.0
    assert not (ep / keys.HAMER_HANDS).exists()


def test_irregular_grid_cells_are_noted(tmp_path):
    ep = write_episode(tmp_path)
    with np.load(ep / keys.PRESSURE_GRIDS) as npz:
        left = npz[keys.KEY_GRID["left"]].copy()
    onhand = channels.layout("left").onhand
    left[:, ~onhand] = 0.0  # a converter that wrote zeros off-hand
    r, c = np.argwhere(onhand)[0]
    left[2, r, c] = np.nan  # one missing on-hand reading
    rewrite_npz(ep, **{keys.KEY_GRID["left"]: left})
    e = read_episode(ep)
    assert np.all(np.isnan(e.pressure[:, 0][:, ~onhand]))
    assert e.pressure[2, 0, r, c] == 0.0
    assert len(e.notes) == 2 and all(keys.KEY_GRID["left"] in n for n in e.notes)


def test_raw_optional(tmp_path):
    ep = write_episode(tmp_path)
    assert read_episode(ep, load_raw=False).raw is None
    lines = (ep / keys.JQ_PRESSURE).read_text().splitlines()
    row = json.loads(lines[1])
    del row[keys.KEY_SENSOR["right"]]
    lines[1] = json.dumps(row)
    (ep / keys.JQ_PRESSURE).write_text("\n".join(lines) + "\n\n")
    e = read_episode(ep)
    assert e.raw is None and any("raw not loaded" in n for n in e.notes)


# ----------------------------------------------------------------------- malformed files
def test_truncated_video(tmp_path):
    ep = write_episode(tmp_path)
    video = ep / keys.CHEST_VIDEO
    video.write_bytes(video.read_bytes()[: video.stat().st_size // 2])
    _expect_error(ep, keys.CHEST_VIDEO, "cannot be opened")


@pytest.mark.parametrize("video_frames", [7, 12])
def test_video_frame_count_mismatch(tmp_path, video_frames):
    ep = write_episode(tmp_path, num_frames=9, video_frames=video_frames)
    _expect_error(ep, keys.CHEST_VIDEO, f"{video_frames} decodable frames", "9")
    _expect_error(ep, keys.CHEST_VIDEO, f"{video_frames} decodable frames", full_video_check=True)
    assert read_episode(ep, check_video=False).num_frames == 9


def test_missing_files(tmp_path):
    files = [keys.WILOR_HANDS, keys.JQ_PRESSURE, keys.PRESSURE_GRIDS, keys.CHEST_VIDEO]
    for i, file in enumerate(files):
        ep = write_episode(tmp_path, name=f"20240501_1015{i:02d}_000")
        (ep / file).unlink()
        _expect_error(ep, file, "missing")


def test_missing_wilor_is_named(tmp_path):
    ep = write_episode(tmp_path, wilor=False)
    err = _expect_error(ep, keys.WILOR_HANDS, "missing")
    assert pickle.loads(pickle.dumps(err)).file == keys.WILOR_HANDS


def test_nan_only_grid(tmp_path):
    ep = write_episode(tmp_path)
    rewrite_npz(ep, **{keys.KEY_GRID["right"]: np.full((9, 21, 21), np.nan, dtype=np.float32)})
    err = _expect_error(ep, keys.PRESSURE_GRIDS, "NaN-only", keys.KEY_GRID["right"])
    assert err.field == keys.KEY_GRID["right"]


def test_grid_not_matching_the_map(tmp_path):
    ep = write_episode(tmp_path)
    with np.load(ep / keys.PRESSURE_GRIDS) as npz:
        left = npz[keys.KEY_GRID["left"]].copy()
    left[:, 2, :] = np.nan  # a whole on-hand finger row never finite
    rewrite_npz(ep, **{keys.KEY_GRID["left"]: left})
    _expect_error(ep, keys.PRESSURE_GRIDS, "NaN in every frame", keys.KEY_GRID["left"])


@pytest.mark.parametrize("file,drop", [(keys.JQ_PRESSURE, 1), (keys.WILOR_HANDS, 2)])
def test_row_count_mismatch(tmp_path, file, drop):
    ep = write_episode(tmp_path, num_frames=9)
    lines = (ep / file).read_text().splitlines()
    (ep / file).write_text("\n".join(lines[:-drop]) + "\n")
    _expect_error(ep, file, f"has {9 - drop} rows", "9 frames", keys.PRESSURE_GRIDS)


def test_grid_field_errors(tmp_path):
    ep = write_episode(tmp_path, num_frames=9)
    rewrite_npz(ep, **{keys.KEY_NUM_FRAMES: np.array(10)})
    _expect_error(ep, keys.PRESSURE_GRIDS, keys.KEY_NUM_FRAMES, "10")
    rewrite_npz(ep, **{keys.KEY_NUM_FRAMES: None, keys.KEY_GRID["left"]: np.zeros((8, 21, 21))})
    _expect_error(ep, keys.PRESSURE_GRIDS, "8 frames")
    rewrite_npz(ep, **{keys.KEY_GRID["left"]: None})
    _expect_error(ep, keys.PRESSURE_GRIDS, "key missing", keys.KEY_GRID["left"])
    (ep / keys.PRESSURE_GRIDS).write_bytes(b"PK\x03\x04 broken zip")
    _expect_error(ep, keys.PRESSURE_GRIDS, "cannot be read")


def test_bad_json(tmp_path):
    ep = write_episode(tmp_path)
    lines = (ep / keys.JQ_PRESSURE).read_text().splitlines()
    lines[3] = lines[3][:40]
    (ep / keys.JQ_PRESSURE).write_text("\n".join(lines))
    _expect_error(ep, keys.JQ_PRESSURE, "line 4")
    ep2 = write_episode(tmp_path, name="20240501_101600_000")
    rows = [json.loads(x) for x in (ep2 / keys.JQ_PRESSURE).read_text().splitlines()]
    rows[2][keys.KEY_TS] = None
    (ep2 / keys.JQ_PRESSURE).write_text("\n".join(json.dumps(r) for r in rows))
    err = _expect_error(ep2, keys.JQ_PRESSURE, "row 2")
    assert err.field == keys.KEY_TS


def test_bad_folder_name(tmp_path):
    ep = write_episode(tmp_path, name="20240501_1015")
    _expect_error(ep, ep.name, "start time")
    with pytest.raises(EpisodeError, match="does not exist"):
        read_episode(tmp_path / "nope")


# -------------------------------------------------------------------------- the corpus
def test_find_and_iterate_episodes(tmp_path):
    good = [write_episode(tmp_path, "Home", "pick_up_toothpaste", "20240501_101500_000"),
            write_episode(tmp_path, "Home", "pick_up_toothpaste", "20240501_101700_500"),
            write_episode(tmp_path, "Office", "use_a_stapler", "20240502_090000_001")]
    bad = write_episode(tmp_path, "Retail", "fold_shorts", "20240503_120000_000", wilor=False)
    (tmp_path / "Home" / "metadata" / "x" / "20240101_000000_000").mkdir(parents=True)
    (tmp_path / "Home" / ".hidden").mkdir()
    (tmp_path / keys.SPLIT_FILE).write_text("{}")
    found = find_episodes(tmp_path)
    assert found == sorted(good + [bad])
    results = list(iter_episodes(tmp_path))
    assert [p for p, _, _ in results] == found
    errors = [(p, err) for p, e, err in results if err is not None]
    assert len(errors) == 1 and errors[0][0] == bad and errors[0][1].file == keys.WILOR_HANDS
    assert {e.scene for _, e, _ in results if e is not None} == {"Home", "Office"}
    assert parse_episode_path(good[1])[2] == datetime(2024, 5, 1, 10, 17, 0, 500000)
    with pytest.raises(FileNotFoundError):
        find_episodes(tmp_path / "absent")


# ---------------------------------------------------------------------- values, timestamps
def test_grid_values_outside_the_range_are_repaired_and_noted_truthfully(tmp_path):
    """+inf used to become 3.4e38 under a note saying "set to 0"; 7.0 and -0.5 passed."""
    ep = write_episode(tmp_path)
    with np.load(ep / keys.PRESSURE_GRIDS) as npz:
        left = npz[keys.KEY_GRID["left"]].copy()
    cells = [tuple(rc) for rc in np.argwhere(channels.layout("left").onhand)]
    left[1][cells[0]], left[2][cells[1]], left[3][cells[2]] = np.inf, 7.0, -0.5
    left[4][cells[3]], left[4][cells[4]] = 1.2, -0.02  # slightly out: clipped
    left[5][cells[5]] = np.nan
    rewrite_npz(ep, **{keys.KEY_GRID["left"]: left})
    e = read_episode(ep)
    on = e.pressure[:, 0][:, channels.layout("left").onhand]
    assert np.isfinite(on).all() and on.min() >= 0.0 and on.max() <= 1.0
    assert (e.pressure[1:4, 0][:, channels.layout("left").onhand] == 0).all()  # rejected frames
    assert e.pressure[4, 0][cells[3]] == 1.0 and e.pressure[4, 0][cells[4]] == 0.0
    text = " | ".join(e.notes)
    assert "1 on-hand cell-frames were NaN; set to 0" in text
    assert "3 frames had +-inf or values outside [-0.05, 1.5] (1 inf cells" in text
    assert "2 on-hand cell-frames slightly outside [0.0, 1.0]" in text and "clipped" in text
    assert e.defects == e.notes
    # each note names its file and array (issue #29: `dtwm bag` refusals named the array only)
    where = f"{keys.PRESSURE_GRIDS} field '{keys.KEY_GRID['left']}': "
    assert e.notes and all(n.startswith(where) for n in e.notes), e.notes


@pytest.mark.parametrize("change, what", [("dup", "not strictly increasing"),
                                          ("back", "not strictly increasing"),
                                          ("gap", "jumps forward")])
def test_timestamp_defects_are_named(tmp_path, change, what):
    from dtwm_data.episode import regular_timestamps, timestamp_problems

    ts = 1700000000.0 + np.arange(9) / 30
    ts[4] = {"dup": ts[3], "back": ts[3] - 5.0, "gap": ts[3] + 5.0}[change]
    problems = timestamp_problems(ts)  # a lone frame 5 s off is also followed by a jump
    assert any(what in p and "first row 4" in p for p in problems), problems
    fixed, n = regular_timestamps(ts)
    assert n == 1 and timestamp_problems(fixed) == []
    np.testing.assert_allclose(fixed, 1700000000.0 + np.arange(9) / 30)

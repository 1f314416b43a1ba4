"""Episode -> bag conversion: lossless round trip, stamps, topics, QoS metadata, errors, CLI."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from dtwm_bags.convert import bag_topic, convert_episode, stamp_ns
from dtwm_bags.reader import BagError, BagReader, read_bag_episode
from dtwm_data import keys
from dtwm_data.episode import EpisodeError, read_episode
from dtwm_msg_adapters import contract as C
from dtwm_msg_adapters.joints import pose_array_to_joints

STORAGES = ("mcap", "sqlite3")
SPEC_TYPES = {
    C.TOPIC_CAMERA: "sensor_msgs/msg/Image",
    **{C.TOPIC_PRESSURE[h]: "sensor_msgs/msg/Image" for h in keys.HANDS},
    **{C.TOPIC_JOINTS[h]: "geometry_msgs/msg/PoseArray" for h in keys.HANDS},
    C.TOPIC_TASK: "std_msgs/msg/String",
}


@pytest.fixture(scope="module")
def episode(bag_episode):
    return read_episode(bag_episode)


@pytest.fixture(scope="module")
def frames(episode):
    return episode.read_frames(0, episode.num_frames)  # (T, 480, 640, 3)


@pytest.mark.parametrize("storage", STORAGES)
def test_round_trip_is_lossless(episode_bags, episode, frames, storage):
    bag, _ = episode_bags[storage]
    back = read_bag_episode(bag)
    t = episode.num_frames
    assert back.frames.shape == (t, keys.CAMERA_H, keys.CAMERA_W, 3)
    assert back.frames.dtype == np.uint8
    np.testing.assert_array_equal(back.frames, frames)  # every pixel
    # float32 grids bit for bit: NaN positions (and payloads) included
    assert back.pressure.dtype == np.float32
    assert np.array_equal(back.pressure.view(np.uint32), episode.pressure.view(np.uint32))
    assert np.isnan(back.pressure).sum() > 0
    np.testing.assert_array_equal(back.joints_valid, episode.joints_valid)
    valid = episode.joints_valid
    assert np.array_equal(back.joints[valid], episode.joints[valid])
    assert np.isnan(back.joints[~valid]).all()
    assert back.task == episode.task


@pytest.mark.parametrize("storage", STORAGES)
def test_joints_float64_exact_and_empty_when_undetected(episode_bags, episode, storage):
    bag, _ = episode_bags[storage]
    for h, hand in enumerate(keys.HANDS):
        with BagReader(bag) as r:
            msgs = [m for _, m in r.messages([C.TOPIC_JOINTS[hand]])]
        assert len(msgs) == episode.num_frames
        for i, msg in enumerate(msgs):
            if not episode.joints_valid[i, h]:
                assert len(msg.poses) == 0, f"{hand} frame {i}: undetected hand must be empty"
                continue
            assert len(msg.poses) == keys.NUM_JOINTS
            got = pose_array_to_joints(msg)  # (21, 3) float64 straight from the message
            assert np.array_equal(got, episode.joints[i, h].astype(np.float64))
            quats = {(p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w)
                     for p in msg.poses}
            assert quats == {(0.0, 0.0, 0.0, 1.0)}
    assert (~episode.joints_valid).any(), "the fixture should hold undetected hands"


@pytest.mark.parametrize("storage", STORAGES)
def test_bag_time_equals_header_stamp(episode_bags, episode, storage):
    bag, _ = episode_bags[storage]
    back = read_bag_episode(bag, frames=False)
    want = np.array([stamp_ns(t) for t in episode.ts], dtype=np.int64)
    for topic in SPEC_TYPES:
        if topic == C.TOPIC_TASK:
            continue
        np.testing.assert_array_equal(back.stamps_ns[topic], want, err_msg=topic)
        np.testing.assert_array_equal(back.bag_times_ns[topic], want, err_msg=topic)
    # independently of read_bag_episode: every stored message, header against bag time
    with BagReader(bag) as r:
        pairs = [(rec.bag_time_ns, m.header.stamp) for rec, m in r.messages()
                 if rec.msgtype != "std_msgs/msg/String"]
    assert len(pairs) == 5 * episode.num_frames
    assert all(s.sec * 10**9 + s.nanosec == t for t, s in pairs)
    assert back.bag_times_ns[C.TOPIC_TASK].tolist() == [want[0]]
    assert abs(want[0] / 1e9 - episode.ts[0]) < 1e-6


@pytest.mark.parametrize("storage", STORAGES)
def test_topics_types_counts_and_frame_ids(episode_bags, episode, storage):
    bag, summary = episode_bags[storage]
    t = episode.num_frames
    with BagReader(bag) as r:
        assert r.storage == storage
        topics = r.topics
        assert set(topics) == {bag_topic(n) for n in SPEC_TYPES}
        for name, msgtype in SPEC_TYPES.items():
            info = r.topic(name)
            assert info.msgtype == msgtype
            assert info.serialization_format == "cdr"
            assert info.count == (1 if name == C.TOPIC_TASK else t)
        assert r.message_count == 5 * t + 1
    assert summary.messages == {bag_topic(n): (1 if n == C.TOPIC_TASK else t) for n in SPEC_TYPES}
    assert summary.frames == t and summary.size_bytes > t * keys.CAMERA_H * keys.CAMERA_W * 3
    back = read_bag_episode(bag, frames=False)
    assert back.frame_ids[C.TOPIC_CAMERA] == {C.CAMERA_FRAME_ID}
    for hand in keys.HANDS:
        assert back.frame_ids[C.TOPIC_PRESSURE[hand]] == {C.PRESSURE_FRAME_ID[hand]}
        assert back.frame_ids[C.TOPIC_JOINTS[hand]] == {C.CAMERA_FRAME_ID}
    with BagReader(bag) as r:
        img = next(m for _, m in r.messages([C.TOPIC_PRESSURE["left"]]))
    assert (img.encoding, img.height, img.width) == (C.PRESSURE_ENCODING, 21, 21)


@pytest.mark.parametrize("storage", STORAGES)
def test_offered_qos_metadata_parses(episode_bags, storage):
    bag, _ = episode_bags[storage]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == storage
    by_topic = {e["topic_metadata"]["name"]: e for e in meta["topics_with_message_count"]}
    for name in SPEC_TYPES:
        (profile,) = by_topic[bag_topic(name)]["topic_metadata"]["offered_qos_profiles"]
        assert profile["reliability"] == "reliable"
        assert profile["history"] == "keep_last" and profile["depth"] >= 1
        want = "transient_local" if name == C.TOPIC_TASK else "volatile"
        assert profile["durability"] == want, name
        assert set(profile["deadline"]) == {"sec", "nsec"}
    # the storage's own copy (mcap channel metadata / sqlite3 topics table), as rosbags parses it
    with BagReader(bag) as r:
        assert r.topic(C.TOPIC_TASK).transient_local
        assert not r.topic(C.TOPIC_CAMERA).transient_local
        assert all(len(t.qos) == 1 for t in r.topics.values())


def test_zstd_compression_is_lossless(bag_episode, episode_bags, tmp_path):
    out = tmp_path / "z"
    summary = convert_episode(bag_episode, out, compression="zstd")
    plain, plain_summary = episode_bags["mcap"]
    with BagReader(out) as a, BagReader(plain) as b:
        assert [(r.topic, r.bag_time_ns, r.data) for r in a.records()] == \
               [(r.topic, r.bag_time_ns, r.data) for r in b.records()]
    assert summary.size_bytes < plain_summary.size_bytes


def test_existing_output_is_refused(bag_episode, episode_bags):
    bag, _ = episode_bags["mcap"]
    before = sorted(p.name for p in bag.iterdir())
    with pytest.raises(BagError, match="exists already"):
        convert_episode(bag_episode, bag)
    assert sorted(p.name for p in bag.iterdir()) == before


def test_bad_episode_names_episode_and_file_and_leaves_no_bag(bag_episode, tmp_path):
    broken = tmp_path / "Home" / "open_a_spray_can" / bag_episode.name
    shutil.copytree(bag_episode, broken)
    (broken / keys.WILOR_HANDS).unlink()
    with pytest.raises(EpisodeError) as err:
        convert_episode(broken, tmp_path / "bag")
    assert keys.WILOR_HANDS in str(err.value) and str(broken) in str(err.value)
    assert not (tmp_path / "bag").exists()


def test_truncated_video_is_reported_and_bag_removed(bag_episode, tmp_path):
    broken = tmp_path / "Home" / "open_a_spray_can" / bag_episode.name
    shutil.copytree(bag_episode, broken)
    video = broken / keys.CHEST_VIDEO
    video.write_bytes(video.read_bytes()[:2000])
    with pytest.raises(EpisodeError, match=keys.CHEST_VIDEO):
        convert_episode(broken, tmp_path / "bag")
    assert not (tmp_path / "bag").exists()


def test_reader_errors_name_the_bag(tmp_path, episode_bags):
    with pytest.raises(BagError, match="no such bag"):
        BagReader(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="empty"):
        BagReader(tmp_path / "empty")
    bag, _ = episode_bags["mcap"]
    with BagReader(bag) as r, pytest.raises(BagError, match="not in bag"):
        r.topic("nope")


def test_cli_prints_summary(bag_episode, tmp_path, capsys):
    from dtwm_ros.cli import main

    assert main(["bag", "--episode", str(bag_episode), "--out", str(tmp_path / "b"),
                 "--storage", "sqlite3", "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "sqlite3" in out and "frames/s" in out and "kB/frame" in out
    for name in SPEC_TYPES:
        assert bag_topic(name) in out
    with BagReader(tmp_path / "b") as r:
        assert r.storage == "sqlite3"


def test_cli_bad_episode_is_a_clear_error(tmp_path, capsys):
    from dtwm_ros.cli import main

    missing = tmp_path / "Home" / "task" / "20240101_000000_000"
    assert main(["bag", "--episode", str(missing), "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert "dtwm bag: error" in err and str(missing) in err
    assert not (tmp_path / "b").exists()


def _one_frame_bag(folder: Path, left_hw=(21, 21), camera_nanosec: int | None = None) -> Path:
    """A one-frame bag of the converter's topics, with a left raster of ``left_hw`` and, when
    given, a camera stamp whose nanosec field is ``camera_nanosec``."""
    from rosbags.rosbag2 import Writer

    from dtwm_bags.convert import offered_qos, topic_types
    from dtwm_msg_adapters.image import array_to_image
    from dtwm_msg_adapters.joints import joints_to_pose_array
    from dtwm_msg_adapters.types import jazzy_typestore, rosbags_types

    store = jazzy_typestore()
    types = rosbags_types(store)
    t_ns = 1_700_000_000_000_000_000
    camera = array_to_image(np.zeros((4, 4, 3), np.uint8), "rgb8", types=types, stamp=t_ns / 1e9)
    if camera_nanosec is not None:
        camera.header.stamp.nanosec = camera_nanosec
    msgs = {
        bag_topic(C.TOPIC_CAMERA): camera,
        bag_topic(C.TOPIC_PRESSURE["left"]): array_to_image(
            np.zeros(left_hw, np.float32), "32FC1", types=types, stamp=t_ns / 1e9),
        bag_topic(C.TOPIC_PRESSURE["right"]): array_to_image(
            np.zeros((21, 21), np.float32), "32FC1", types=types, stamp=t_ns / 1e9),
        **{bag_topic(C.TOPIC_JOINTS[h]): joints_to_pose_array(None, types=types)
           for h in keys.HANDS},
    }
    with Writer(folder, version=9) as w:
        qos = offered_qos()
        for name, msgtype in topic_types().items():
            conn = w.add_connection(name, msgtype, typestore=store, offered_qos_profiles=[qos[name]])
            if name in msgs:
                w.write(conn, t_ns, store.serialize_cdr(msgs[name], msgtype))
    return folder


def test_malformed_message_in_bag_names_topic_and_field(tmp_path):
    """A bag whose left raster is 20x20: reading it back names the topic, time and field."""
    with pytest.raises(BagError) as err:
        read_bag_episode(_one_frame_bag(tmp_path / "bad", left_hw=(20, 20)))
    text = str(err.value)
    assert C.TOPIC_PRESSURE["left"] in text and "Image.height" in text and "bad" in text


def test_nanosec_of_1e9_in_a_bag_is_an_error_not_extra_seconds(tmp_path):
    with pytest.raises(BagError) as err:
        read_bag_episode(_one_frame_bag(tmp_path / "bad", camera_nanosec=1_500_000_000))
    text = str(err.value)
    assert C.TOPIC_CAMERA in text and "Time.nanosec: nanosec 1500000000 outside" in text


def _shift_ts(episode: Path, row: int, delta: float) -> None:
    """Set row ``row``'s ts to row ``row - 1``'s plus ``delta`` seconds."""
    path = episode / keys.JQ_PRESSURE
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    rows[row][keys.KEY_TS] = rows[row - 1][keys.KEY_TS] + delta
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))


@pytest.mark.parametrize("delta", [-5.0, 0.0])  # 5 s backwards, a duplicate stamp
def test_broken_timestamps_are_refused_unless_allow_repairs(bag_episode, tmp_path, capsys, delta):
    from dtwm_ros.cli import main

    broken = tmp_path / "Home" / "open_a_spray_can" / bag_episode.name
    shutil.copytree(bag_episode, broken)
    _shift_ts(broken, 20, delta)
    assert main(["bag", "--episode", str(broken), "--out", str(tmp_path / "b"),
                 "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "not strictly increasing" in err and "--allow-repairs" in err
    assert not (tmp_path / "b").exists()
    assert main(["bag", "--episode", str(broken), "--out", str(tmp_path / "b"),
                 "--no-progress", "--allow-repairs"]) == 0
    out = capsys.readouterr().out
    assert "not strictly increasing" in out and "1 frame(s) re-stamped" in out
    with BagReader(tmp_path / "b") as r:
        assert r.duration_s == pytest.approx((read_episode(broken).num_frames - 1) / 30,
                                             abs=0.01)


def test_inf_grid_cell_is_refused_then_written_as_zero(bag_episode, tmp_path):
    from dtwm_data.channels import layout
    from dtwm_data.episode import read_episode

    broken = tmp_path / "Home" / "open_a_spray_can" / bag_episode.name
    shutil.copytree(bag_episode, broken)
    with np.load(broken / keys.PRESSURE_GRIDS) as npz:
        data = {k: npz[k] for k in npz.files}
    cell = tuple(np.argwhere(layout("left").onhand)[0])
    data[keys.KEY_GRID["left"]][10][cell] = np.inf
    np.savez(broken / keys.PRESSURE_GRIDS, **data)
    with pytest.raises(EpisodeError, match=r"\+-inf") as refused:
        convert_episode(broken, tmp_path / "b")
    # issue #29: the refusal names the file and the array, not the array alone
    assert refused.value.file == keys.PRESSURE_GRIDS, str(refused.value)
    assert f"{keys.PRESSURE_GRIDS} field '{keys.KEY_GRID['left']}': 1 frames had +-inf" \
        in str(refused.value)
    assert not (tmp_path / "b").exists()
    summary = convert_episode(broken, tmp_path / "b", allow_repairs=True)
    assert any("+-inf" in n for n in summary.notes)
    grids = read_bag_episode(tmp_path / "b", frames=False).pressure[:, 0]  # (T, 21, 21)
    assert grids[10][cell] == 0.0 and np.nanmax(grids) <= 1.0
    np.testing.assert_array_equal(grids, read_episode(broken).pressure[:, 0])


def test_compressed_camera_png_is_lossless_and_jpeg_is_close(bag_episode, frames, tmp_path,
                                                             capsys):
    """``--camera-format png|jpeg``: CompressedImage on /camera/image_raw/compressed (raw
    Image topic absent), image_transport's format string, header stamps = bag times."""
    from dtwm_msg_adapters.image import compressed_to_rgb
    from dtwm_msg_adapters.types import jazzy_typestore, stamp_to_ns
    from dtwm_ros.cli import main

    store = jazzy_typestore()
    for fmt in ("png", "jpeg"):
        out = tmp_path / fmt
        assert main(["bag", "--episode", str(bag_episode), "--out", str(out),
                     "--camera-format", fmt, "--no-progress"]) == 0
        assert "/camera/image_raw/compressed" in capsys.readouterr().out
        with BagReader(out) as r:
            assert r.topics["/camera/image_raw/compressed"].msgtype == \
                "sensor_msgs/msg/CompressedImage"
            assert "/camera/image_raw" not in r.topics
            recs = [rec for rec in r.records() if rec.topic == "/camera/image_raw/compressed"]
        assert len(recs) == len(frames)
        msgs = [store.deserialize_cdr(rec.data, rec.msgtype) for rec in recs]
        assert all(stamp_to_ns(m.header.stamp) == rec.bag_time_ns for m, rec in zip(msgs, recs))
        assert msgs[0].format == f"rgb8; {fmt} compressed bgr8"
        back = np.stack([compressed_to_rgb(m) for m in msgs])
        if fmt == "png":
            np.testing.assert_array_equal(back, frames)
        else:  # lossy: the synthetic frames' mean absolute error at quality 90
            assert np.abs(back.astype(int) - frames).mean() < 4.0


def test_bad_camera_format_is_refused(bag_episode, tmp_path):
    with pytest.raises(ValueError, match="camera_format"):
        convert_episode(bag_episode, tmp_path / "b", camera_format="h264")

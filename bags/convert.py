"""An EgoTouch episode -> a rosbag2 bag with the topics and types of the ROS contract.

One message per frame and topic, each stamped with the episode's ``ts`` for that frame and
written at a bag (receive) time equal to its ``header.stamp``, so ``ros2 bag play`` reproduces
the recording's timing and stamp-aligned consumers see exactly the corpus alignment:

- ``/camera/image_raw`` (sensor_msgs/Image): the decoded ``chest.mp4`` frame, rgb8 640x480;
- ``/glove/{left,right}/pressure`` (sensor_msgs/Image): the corpus 21x21 grid, 32FC1, NaN
  off-hand;
- ``/hands/{left,right}/joints`` (geometry_msgs/PoseArray): 21 joints, metres, camera frame;
  empty when the hand was not detected;
- ``/task`` (std_msgs/String): the task name, once, at the first frame's time.

With ``camera_format`` ``jpeg`` or ``png`` the camera goes to ``/camera/image_raw/compressed``
as sensor_msgs/CompressedImage instead (image_transport's compressed topic and format string),
for the predictor's ``camera_transport:=compressed``; png is lossless, jpeg (quality 90) not.

Otherwise lossless by construction: pixels are the decoded frames' bytes, grids their float32 bits
(NaN positions included), joints float32 widened to float64 exactly. Message layouts come from
``dtwm_msg_adapters``; this module only decides topics, stamps, QoS and order.

Topic names are stored fully qualified (``/camera/image_raw``), as ``ros2 bag record`` stores
them; in the root namespace they are the contract's relative names.
"""

from __future__ import annotations

import math
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dtwm_bags.reader import BagError, BagReader
from dtwm_data import keys
from dtwm_data.files import fsync_path as _fsync
from dtwm_msg_adapters import contract as C
from dtwm_msg_adapters.types import jazzy_typestore

STORAGES = ("mcap", "sqlite3")
COMPRESSIONS = ("none", "zstd")
MSGTYPE_IMAGE = "sensor_msgs/msg/Image"
MSGTYPE_COMPRESSED = "sensor_msgs/msg/CompressedImage"
CAMERA_FORMATS = ("raw", "jpeg", "png")
MSGTYPE_POSE_ARRAY = "geometry_msgs/msg/PoseArray"
MSGTYPE_STRING = "std_msgs/msg/String"
BAG_VERSION = 9  # rosbag2 metadata version of Jazzy (pinned: a newer one would not open there)


def bag_topic(name: str) -> str:
    """The stored (fully qualified) name of a contract topic."""
    return "/" + name.lstrip("/")


# ------------------------------------------------------------------------- offered QoS
def _qos(reliability: str, durability: str, depth: int):
    """A recorded offer as rmw reports it for a default-configured publisher: keep-last,
    automatic liveliness and infinite deadline/lifespan/lease (RMW_DURATION_INFINITE, the
    value Jazzy's rosbag2 records and reads back as "unset")."""
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    inf = QosTime(9223372036, 854775807)
    return Qos(
        QosHistory.KEEP_LAST, depth, QosReliability[reliability], QosDurability[durability],
        inf, inf, QosLiveliness.AUTOMATIC, inf, False,
    )


def camera_topic(camera_format: str = "raw") -> str:
    """The stored camera topic of a ``camera_format``."""
    return bag_topic(C.TOPIC_CAMERA if camera_format == "raw" else C.TOPIC_CAMERA_COMPRESSED)


def offered_qos(camera_format: str = "raw") -> dict[str, Any]:
    """The QoS each topic's publisher is recorded as offering (one profile per topic).

    - camera, pressure, joints: reliable, volatile, keep-last 10: the ROS default profile, which
      is what the common camera drivers (RealSense, ZED, usb_cam) offer by default. A reliable
      *offer* matches every subscriber: a best-effort one (the predictor's sensor-data
      subscription, which drops late frames) and a reliable one (RViz, ``ros2 topic echo``, a
      test) alike, whereas a best-effort offer would leave reliable subscribers without data
      once ``ros2 bag play`` republishes it. Each subscriber still chooses loss-tolerance.
    - task: reliable, transient local, depth 1, so a late joiner still receives it.
    """
    out = {camera_topic(camera_format): _qos("RELIABLE", "VOLATILE", 10)}
    for hand in keys.HANDS:
        out[bag_topic(C.TOPIC_PRESSURE[hand])] = _qos("RELIABLE", "VOLATILE", 10)
    for hand in keys.HANDS:
        out[bag_topic(C.TOPIC_JOINTS[hand])] = _qos("RELIABLE", "VOLATILE", 10)
    out[bag_topic(C.TOPIC_TASK)] = _qos("RELIABLE", "TRANSIENT_LOCAL", 1)
    return out


def topic_types(camera_format: str = "raw") -> dict[str, str]:
    """Stored topic name -> message type, in the order the bag lists them."""
    out = {camera_topic(camera_format):
           MSGTYPE_IMAGE if camera_format == "raw" else MSGTYPE_COMPRESSED}
    out.update({bag_topic(C.TOPIC_PRESSURE[h]): MSGTYPE_IMAGE for h in keys.HANDS})
    out.update({bag_topic(C.TOPIC_JOINTS[h]): MSGTYPE_POSE_ARRAY for h in keys.HANDS})
    out[bag_topic(C.TOPIC_TASK)] = MSGTYPE_STRING
    return out


# ---------------------------------------------------------------------------- messages
class _Builders:
    """The contract's messages as rosbags classes, built by ``dtwm_msg_adapters``."""

    def __init__(self, store: Any, camera_format: str = "raw") -> None:
        from dtwm_msg_adapters import types

        self.types = types.rosbags_types(store)
        self._ns_to_stamp = types.ns_to_stamp
        self.camera_format = camera_format

    def stamp(self, time_ns: int) -> Any:
        return self._ns_to_stamp(time_ns, self.types)

    def image(self, rgb: np.ndarray, time_ns: int) -> Any:
        from dtwm_msg_adapters.image import rgb_to_compressed, rgb_to_image

        if self.camera_format != "raw":
            return rgb_to_compressed(rgb, self.camera_format, types=self.types,
                                     stamp=self.stamp(time_ns), frame_id=C.CAMERA_FRAME_ID)
        return rgb_to_image(rgb, "rgb8", types=self.types, stamp=self.stamp(time_ns),
                            frame_id=C.CAMERA_FRAME_ID)

    def raster(self, grid: np.ndarray, hand: str, time_ns: int) -> Any:
        from dtwm_msg_adapters.pressure import grid_to_raster

        return grid_to_raster(grid, hand, types=self.types, stamp=self.stamp(time_ns),
                              frame_id=C.PRESSURE_FRAME_ID[hand])

    def poses(self, joints: np.ndarray | None, time_ns: int) -> Any:
        from dtwm_msg_adapters.joints import joints_to_pose_array

        return joints_to_pose_array(joints, types=self.types, stamp=self.stamp(time_ns),
                                    frame_id=C.CAMERA_FRAME_ID)

    def string(self, text: str) -> Any:
        return self.types.String(data=str(text))


def stamp_ns(ts: float) -> int:
    """Episode ``ts`` (float64 epoch seconds) -> the integer-ns stamp and bag time of a frame
    (nearest nanosecond; see ``dtwm_msg_adapters.types.sec_to_ns``)."""
    from dtwm_msg_adapters.types import sec_to_ns

    return sec_to_ns(ts)


# ----------------------------------------------------------------------------- summary
@dataclass
class ConversionSummary:
    """What ``convert_episode`` wrote."""

    episode: Path
    bag: Path
    storage: str
    compression: str
    frames: int
    messages: dict[str, int] = field(default_factory=dict)
    """Messages per stored topic name."""
    duration_s: float = 0.0
    """Bag time from the first to the last message."""
    size_bytes: int = 0
    """Bytes on disk of the bag directory."""
    seconds: float = 0.0
    """Wall time the conversion took (episode decode included)."""
    notes: list[str] = field(default_factory=list)
    """What the reader noted about the episode (``Episode.notes``) and what was repaired."""

    @property
    def frames_per_second(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else math.inf

    @property
    def bytes_per_frame(self) -> float:
        return self.size_bytes / self.frames if self.frames else 0.0

    def format(self) -> str:
        """The multi-line summary ``dtwm bag`` prints."""
        width = max(len(t) for t in self.messages) if self.messages else 5
        lines = [
            f"bag:       {self.bag}  ({self.storage}, compression {self.compression})",
            f"episode:   {self.episode}",
            f"frames:    {self.frames}   duration {self.duration_s:.3f} s",
            f"size:      {self.size_bytes / 1e6:.2f} MB ({self.bytes_per_frame / 1e3:.1f} kB/frame)",
            f"converted: {self.seconds:.2f} s ({self.frames_per_second:.1f} frames/s)",
            "messages:",
        ]
        lines += [f"  {t:<{width}}  {n}" for t, n in self.messages.items()]
        lines.append(f"  {'total':<{width}}  {sum(self.messages.values())}")
        lines += ["notes:"] + [f"  {n}" for n in self.notes] if self.notes else ["notes:     none"]
        return "\n".join(lines)


# --------------------------------------------------------------------------- conversion
class _Writer:
    """A rosbags Writer with the contract's connections, serializing adapter-built messages."""

    def __init__(self, out: Path, storage: str, compression: str,
                 camera_format: str = "raw") -> None:
        from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

        self.store = jazzy_typestore()
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        self.writer = Writer(out, version=BAG_VERSION, storage_plugin=plugin)
        if compression == "zstd":
            # mcap: zstd chunks, transparent to any mcap reader; sqlite3: per-message zstd,
            # which rosbag2 decompresses on read (metadata.yaml records the mode).
            mode = CompressionMode.STORAGE if storage == "mcap" else CompressionMode.MESSAGE
            self.writer.set_compression(mode, CompressionFormat.ZSTD)
        self.writer.open()
        qos = offered_qos(camera_format)
        self.camera = camera_topic(camera_format)
        self.conns = {
            name: self.writer.add_connection(
                name, msgtype, typestore=self.store, offered_qos_profiles=[qos[name]]
            )
            for name, msgtype in topic_types(camera_format).items()
        }
        self.counts = {name: 0 for name in self.conns}

    def write(self, topic: str, time_ns: int, msg: Any) -> None:
        conn = self.conns[topic]
        self.writer.write(conn, time_ns, self.store.serialize_cdr(msg, conn.msgtype))
        self.counts[topic] += 1

    def close(self) -> None:
        self.writer.close()

    def abort(self) -> None:
        self.writer.abort()


def _check_episode(ep: Any) -> None:
    """The array shapes the writer relies on (read_episode guarantees them; a stand-in
    episode object might not), each mismatch named by the file the array comes from."""
    from dtwm_data.episode import EpisodeError

    t = ep.num_frames
    if t < 1:
        raise EpisodeError(ep.path, keys.PRESSURE_GRIDS, "episode has no frames")
    g, j = keys.GRID_SIZE, keys.NUM_JOINTS
    checks = (
        (keys.JQ_PRESSURE, "ts", ep.ts, (t,)),
        (keys.PRESSURE_GRIDS, "pressure", ep.pressure, (t, 2, g, g)),
        (keys.WILOR_HANDS, "joints", ep.joints, (t, 2, j, 3)),
        (keys.WILOR_HANDS, "joints_valid", ep.joints_valid, (t, 2)),
    )
    for file, name, value, want in checks:
        if tuple(np.shape(value)) != want:
            raise EpisodeError(ep.path, file, f"shape {tuple(np.shape(value))}, expected {want}",
                               field=name)
    if not np.all(np.isfinite(ep.ts)):
        raise EpisodeError(ep.path, keys.JQ_PRESSURE, "non-finite timestamps", field=keys.KEY_TS)


def _accept(ep: Any, allow_repairs: bool) -> tuple[np.ndarray, list[str]]:
    """The frame stamps to write and the notes to report; a defective episode is refused
    unless ``allow_repairs`` (then its timestamps are regularised and the repair noted)."""
    from dtwm_data.episode import EpisodeError, regular_timestamps, timestamp_problems

    notes = list(getattr(ep, "notes", []))
    defects = list(getattr(ep, "defects", notes))
    for problem in (f"{keys.JQ_PRESSURE}: {p}" for p in timestamp_problems(ep.ts)):
        if problem not in defects:  # an episode object that did not come from read_episode
            notes.append(problem)
            defects.append(problem)
    if defects and not allow_repairs:
        raise EpisodeError(ep.path, _file_named(defects),
                           "refused, the bag would not be the recording: " + "; ".join(defects)
                           + " (--allow-repairs writes it repaired)")
    ts, n = regular_timestamps(ep.ts)
    if n:
        notes.append(f"{keys.JQ_PRESSURE}: {n} frame(s) re-stamped one period after their "
                     f"predecessor (--allow-repairs)")
    return ts, notes


def _file_named(notes: list[str]) -> str:
    """The episode file the notes are about (each note begins with its file), for the error's
    subject; "episode" when they name several or none."""
    files = {f for f in (keys.PRESSURE_GRIDS, keys.JQ_PRESSURE, keys.CHEST_VIDEO, keys.WILOR_HANDS)
             for n in notes if n.startswith(f)}
    return files.pop() if len(files) == 1 else "episode"


def _write_frames(w: _Writer, ep: Any, ts: np.ndarray, build: _Builders, progress: bool) -> None:
    from dtwm_data.episode import EpisodeError

    t = ep.num_frames
    bar = _progress(t, f"bag {Path(ep.path).name}", progress)
    n = 0
    try:
        # One sequential decode from frame 0: exact frames (no seek), one frame in memory.
        for n, frame in enumerate(ep.iter_frames(0, t), 1):  # (480, 640, 3) uint8 RGB
            _write_frame(w, ep, float(ts[n - 1]), build, n - 1, frame)
            bar.update(1)
    finally:
        bar.close()
    if n != t:
        raise EpisodeError(ep.path, keys.CHEST_VIDEO, f"decoded {n} frames where ts has {t}")


def _write_frame(w: _Writer, ep: Any, ts: float, build: _Builders, i: int,
                 frame: np.ndarray) -> None:
    time_ns = stamp_ns(ts)  # header.stamp and bag time alike
    w.write(w.camera, time_ns, build.image(frame, time_ns))
    for h, hand in enumerate(keys.HANDS):
        w.write(bag_topic(C.TOPIC_PRESSURE[hand]), time_ns,
                build.raster(ep.pressure[i, h], hand, time_ns))
    for h, hand in enumerate(keys.HANDS):
        joints = ep.joints[i, h]  # (21, 3) float32, metres
        detected = bool(ep.joints_valid[i, h]) and bool(np.all(np.isfinite(joints)))
        w.write(bag_topic(C.TOPIC_JOINTS[hand]), time_ns,
                build.poses(joints if detected else None, time_ns))


def convert_episode(
    episode: Path | str,
    out: Path | str,
    *,
    storage: str = "mcap",
    compression: str = "none",
    progress: bool = False,
    allow_repairs: bool = False,
    camera_format: str = "raw",
) -> ConversionSummary:
    """Write the episode folder ``episode`` as a new rosbag2 bag at ``out``.

    Args:
        episode: an EgoTouch episode folder (``<Scene>/<task>/<YYYYMMDD_HHMMSS_mmm>``).
        out: the bag directory to create; must not exist.
        storage: ``mcap`` (default, as Jazzy's ``ros2 bag record``) or ``sqlite3``.
        compression: ``none`` or ``zstd`` (lossless either way).
        progress: show a tqdm bar.
        camera_format: ``raw`` (sensor_msgs/Image, default), ``jpeg`` or ``png``
            (sensor_msgs/CompressedImage on ``/camera/image_raw/compressed``).
        allow_repairs: write an episode with ``Episode.defects`` (grid repairs, bad timestamps,
            then regularised by ``regular_timestamps``); notes are in the summary either way.

    Raises:
        dtwm_data.episode.EpisodeError: the episode is unreadable (names episode and file) or
            defective without ``allow_repairs`` (lists the defects).
        BagError: ``out`` exists or the bag cannot be written.
    """
    from rosbags.rosbag2 import WriterError

    from dtwm_data.episode import read_episode

    if storage not in STORAGES:
        raise ValueError(f"storage must be one of {STORAGES}, got {storage!r}")
    if compression not in COMPRESSIONS:
        raise ValueError(f"compression must be one of {COMPRESSIONS}, got {compression!r}")
    if camera_format not in CAMERA_FORMATS:
        raise ValueError(f"camera_format must be one of {CAMERA_FORMATS}, got {camera_format!r}")
    out = Path(out)
    if out.exists():
        raise BagError(out, "exists already; rosbag2 bags are written to a new directory")
    t0 = time.perf_counter()
    ep = read_episode(Path(episode))
    _check_episode(ep)
    ts, notes = _accept(ep, allow_repairs)
    build = _Builders(jazzy_typestore(), camera_format)
    # Written under a staging folder beside ``out`` and renamed when complete (the bag inside
    # it already has its final name, so its storage file is named as ``out``'s would be): a
    # killed or failed conversion never leaves a bag at ``out``.
    stage = out.with_name(f".{out.name}.partial")
    shutil.rmtree(stage, ignore_errors=True)  # a conversion that was killed
    w = None
    try:
        stage.mkdir(parents=True)
        w = _Writer(stage / out.name, storage, compression, camera_format)
        w.write(bag_topic(C.TOPIC_TASK), stamp_ns(float(ts[0])), build.string(ep.task))
        _write_frames(w, ep, ts, build, progress)
        w.close()
        _publish_bag(stage / out.name, out)
    except BaseException as exc:
        if w is not None:
            w.abort()
        shutil.rmtree(stage, ignore_errors=True)
        if isinstance(exc, (OSError, WriterError)):
            raise BagError(out, f"cannot write the bag (nothing left behind): {exc}") from exc
        raise
    with BagReader(out) as bag:
        duration, size = bag.duration_s, bag.size_bytes
    return ConversionSummary(
        episode=Path(ep.path), bag=out, storage=storage, compression=compression,
        frames=ep.num_frames, messages=dict(w.counts), duration_s=duration,
        size_bytes=size, seconds=time.perf_counter() - t0, notes=notes,
    )


def _publish_bag(staged: Path, out: Path) -> None:
    """fsync the staged bag's files, then rename it to ``out`` (atomic on one filesystem)."""
    for f in (*staged.iterdir(), staged):
        _fsync(f)
    os.rename(staged, out)
    staged.parent.rmdir()
    _fsync(out.parent)



def _progress(total: int, desc: str, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="frame", disable=not enabled, leave=False)

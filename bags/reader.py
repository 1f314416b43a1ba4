"""Reading rosbag2 bags (mcap or sqlite3) back into raw records, messages and episode arrays.

Three levels, each built on the one before:

- :class:`BagReader` — topics with their recorded QoS, and :class:`BagRecord` streams of the
  original serialized bytes in bag-time order (what a player republishes);
- :meth:`BagReader.messages` — the same records deserialized with the ROS 2 Jazzy typestore
  (rosbags message classes);
- :func:`read_bag_episode` — a bag written by :mod:`dtwm_bags.convert` back into the arrays of
  an EgoTouch episode (frames, pressure rasters, joints, stamps, task), decoded by
  ``dtwm_msg_adapters`` so this module knows no message layout.

Nothing here imports rclpy.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dtwm_bags.replay import NS_PER_S, normalize_topic, topic_selected
from dtwm_data import keys
from dtwm_data.errors import SubjectError
from dtwm_msg_adapters import contract as C
from dtwm_msg_adapters.types import jazzy_typestore


class BagError(SubjectError, RuntimeError):
    """A bag that cannot be read, or lacks what the caller needs; the message names the bag."""

    def __init__(self, bag: Path | str, reason: str) -> None:
        self.bag = Path(bag)
        super().__init__(str(self.bag), reason)


@dataclass(frozen=True)
class BagTopic:
    """One topic of a bag as ``ros2 bag info`` lists it."""

    name: str
    msgtype: str
    """``pkg/msg/Name``, as rosbag2 writes it."""
    count: int
    serialization_format: str
    qos: tuple = ()
    """The recorded offered QoS profiles (``rosbags.interfaces.Qos``), one per publisher."""

    @property
    def transient_local(self) -> bool:
        """True when every recorded publisher offered transient-local durability."""
        from rosbags.interfaces import QosDurability

        return bool(self.qos) and all(
            q.durability == QosDurability.TRANSIENT_LOCAL for q in self.qos)


@dataclass(frozen=True)
class BagRecord:
    """One stored message: its topic, bag (receive) time and untouched serialized bytes."""

    topic: str
    msgtype: str
    bag_time_ns: int
    data: bytes


class BagReader:
    """A rosbag2 bag opened for reading; use as a context manager.

    ``BagReader(path)`` accepts the bag directory (with ``metadata.yaml``) of either storage, or
    a bare ``.mcap`` / ``.db3`` file.
    """

    def __init__(self, path: Path | str) -> None:
        from rosbags.rosbag2 import Reader
        from rosbags.rosbag2.errors import ReaderError

        self.path = Path(path)
        if not self.path.exists():
            raise BagError(self.path, "no such bag (expected a rosbag2 directory)")
        try:
            self._reader = Reader(self.path)
            self._reader.open()
        except (ReaderError, FileNotFoundError) as exc:
            raise BagError(self.path, f"not a readable rosbag2 bag: {exc}") from exc
        self._connections = {normalize_topic(c.topic): c for c in self._reader.connections}

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._reader.close()

    # ------------------------------------------------------------------- metadata
    @property
    def storage(self) -> str:
        """``mcap`` or ``sqlite3``."""
        files = [self.path] if self.path.is_file() else sorted(self.path.iterdir())
        suffixes = {f.suffix for f in files}
        return "mcap" if ".mcap" in suffixes else "sqlite3" if ".db3" in suffixes else "unknown"

    @property
    def start_ns(self) -> int:
        return int(self._reader.start_time)

    @property
    def end_ns(self) -> int:
        """Time of the last message (rosbags' ``end_time`` is one past it)."""
        return int(self._reader.end_time) - 1 if self.message_count else self.start_ns

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / NS_PER_S

    @property
    def message_count(self) -> int:
        return int(self._reader.message_count)

    @property
    def size_bytes(self) -> int:
        """Bytes on disk of the whole bag directory."""
        return sum(p.stat().st_size for p in self.path.rglob("*") if p.is_file())

    @property
    def topics(self) -> dict[str, BagTopic]:
        """Topics by their stored name, in the order they were added."""
        out = {}
        for conn in self._reader.connections:
            ext = conn.ext
            out[conn.topic] = BagTopic(
                name=conn.topic,
                msgtype=conn.msgtype,
                count=int(conn.msgcount),
                serialization_format=getattr(ext, "serialization_format", "cdr"),
                qos=tuple(getattr(ext, "offered_qos_profiles", ()) or ()),
            )
        return out

    def topic(self, name: str) -> BagTopic:
        """The topic ``name`` (slash-insensitive); BagError naming the topic when absent."""
        conn = self._connections.get(normalize_topic(name))
        if conn is None:
            have = ", ".join(sorted(self.topics)) or "none"
            raise BagError(self.path, f"topic {name!r} not in bag (topics: {have})")
        return self.topics[conn.topic]

    # ------------------------------------------------------------------- records
    def records(
        self,
        topics: Iterable[str] = (),
        start_ns: int | None = None,
        stop_ns: int | None = None,
    ) -> Iterator[BagRecord]:
        """Stored messages in bag-time order with their original bytes.

        Args:
            topics: names to keep (slash-insensitive); empty keeps all.
            start_ns: keep messages at or after this bag time.
            stop_ns: keep messages before this bag time.
        """
        topics = tuple(topics)
        conns = [c for c in self._reader.connections if topic_selected(c.topic, topics)]
        if topics and not conns:
            return
        for conn, stamp, raw in self._reader.messages(conns, start=start_ns, stop=stop_ns):
            # rclpy's Publisher.publish takes exactly ``bytes`` for serialized messages.
            data = raw if isinstance(raw, bytes) else bytes(raw)
            yield BagRecord(conn.topic, conn.msgtype, int(stamp), data)

    def messages(self, topics: Iterable[str] = (),
                 **window: Any) -> Iterator[tuple[BagRecord, Any]]:
        """``(record, message)`` pairs, the message deserialized with the Jazzy typestore."""
        store = jazzy_typestore()
        for rec in self.records(topics, **window):
            try:
                msg = store.deserialize_cdr(rec.data, rec.msgtype)
            except Exception as exc:  # noqa: BLE001 - rosbags raises several error types
                raise BagError(
                    self.path, f"message on {rec.topic} at {rec.bag_time_ns} ns does not "
                    f"deserialize as {rec.msgtype}: {exc}"
                ) from exc
            yield rec, msg


# ----------------------------------------------------------------------- episode arrays
@dataclass
class BagEpisode:
    """A converted episode read back from its bag (arrays in the corpus conventions)."""

    task: str | None
    """The one ``task`` message's text; None when the bag has none."""
    stamps_ns: dict[str, np.ndarray] = field(default_factory=dict)
    """Per topic (spec name, no slash): ``header.stamp`` of each message, int64 ns."""
    bag_times_ns: dict[str, np.ndarray] = field(default_factory=dict)
    """Per topic: the bag (receive) time of each message, int64 ns."""
    frames: np.ndarray | None = None
    """(T, H, W, 3) uint8 RGB, or None when not read."""
    pressure: np.ndarray | None = None
    """(T, 2, 21, 21) float32, NaN off-hand, hands in ``keys.HANDS`` order."""
    joints: np.ndarray | None = None
    """(T, 2, 21, 3) float32 (the bag holds float64; converted episodes hold float32 values)."""
    joints_valid: np.ndarray | None = None
    """(T, 2) bool: False where the PoseArray was empty (hand not detected)."""
    frame_ids: dict[str, set[str]] = field(default_factory=dict)
    """Per topic: the distinct ``header.frame_id`` values seen."""


def _decode(path: Path, topic: str, stamp: int, fn, *args):
    # Adapter errors name the field; add the bag, topic and time so the bad message is findable.
    try:
        return fn(*args)
    except (ValueError, TypeError) as exc:
        raise BagError(path, f"{topic} at {stamp} ns: {exc}") from exc


def read_bag_episode(path: Path | str, frames: bool = True) -> BagEpisode:
    """Read a bag written by ``dtwm_bags.convert`` back into episode arrays.

    Args:
        path: the bag directory.
        frames: also decode every camera frame (T x 0.9 MB for 640x480); False still reads
            the camera's stamps and frame ids, not its pixels.

    Raises:
        BagError: a missing topic, or a message whose layout the adapters refuse.
    """
    from dtwm_msg_adapters import image as image_ad
    from dtwm_msg_adapters import joints as joints_ad
    from dtwm_msg_adapters import pressure as pressure_ad
    from dtwm_msg_adapters.types import stamp_to_ns

    path = Path(path)
    wanted = _episode_topics()
    lists: dict[str, list] = {t: [] for t in wanted}
    stamps: dict[str, list[int]] = {t: [] for t in wanted}
    times: dict[str, list[int]] = {t: [] for t in wanted}
    ids: dict[str, set[str]] = {t: set() for t in wanted}
    task = None
    with BagReader(path) as bag:
        for name in wanted[:-1]:
            bag.topic(name)  # a clear error when a stamped topic is missing (task is optional)
        for rec, msg in bag.messages(wanted):
            name = normalize_topic(rec.topic)
            times[name].append(rec.bag_time_ns)
            if name == C.TOPIC_TASK:
                task = str(msg.data) if task is None else task
                continue
            stamp = _decode(path, name, rec.bag_time_ns, stamp_to_ns, msg.header)  # bag time
            stamps[name].append(stamp)
            ids[name].add(str(msg.header.frame_id))
            if name == C.TOPIC_CAMERA:
                if frames:  # a copy: the message view would pin the whole serialized buffer
                    lists[name].append(
                        _decode(path, name, stamp, image_ad.image_to_rgb, msg, True))
            elif name in C.TOPIC_PRESSURE.values():
                lists[name].append(_decode(path, name, stamp, pressure_ad.raster_to_grid, msg))
            else:
                lists[name].append(_decode(path, name, stamp, joints_ad.pose_array_to_joints, msg))
    counts = {t: len(v) for t, v in stamps.items() if t != C.TOPIC_TASK}
    if len(set(counts.values())) != 1 or not counts[C.TOPIC_CAMERA]:
        raise BagError(path, f"not one message per frame on every topic: {counts}")
    return _assemble(task, lists, stamps, times, ids, frames)


def _episode_topics() -> list[str]:
    """The converter's topics, stamped ones first, ``task`` last."""
    return [
        C.TOPIC_CAMERA,
        *(C.TOPIC_PRESSURE[h] for h in keys.HANDS),
        *(C.TOPIC_JOINTS[h] for h in keys.HANDS),
        C.TOPIC_TASK,
    ]


def _assemble(task, lists, stamps, times, ids, frames: bool) -> BagEpisode:
    out = BagEpisode(task=task, frame_ids=ids)
    out.stamps_ns = {t: np.asarray(v, dtype=np.int64) for t, v in stamps.items()
                     if t != C.TOPIC_TASK}
    out.bag_times_ns = {t: np.asarray(v, dtype=np.int64) for t, v in times.items()}
    if frames and lists[C.TOPIC_CAMERA]:
        out.frames = np.stack(lists[C.TOPIC_CAMERA])  # (T, H, W, 3)
    out.pressure = np.stack(
        [np.stack(lists[C.TOPIC_PRESSURE[h]]) for h in keys.HANDS], axis=1
    ).astype(np.float32, copy=False)  # (T, 2, 21, 21)
    joints, valid = [], []
    for h in keys.HANDS:
        # pose_array_to_joints gives (21, 3) float64 or None ("not detected")
        per = lists[C.TOPIC_JOINTS[h]]
        valid.append(np.array([j is not None for j in per], dtype=bool))
        joints.append(
            np.stack([np.full((keys.NUM_JOINTS, 3), np.nan) if j is None else j for j in per])
        )
    out.joints = np.stack(joints, axis=1).astype(np.float32)  # (T, 2, 21, 3)
    out.joints_valid = np.stack(valid, axis=1)  # (T, 2)
    return out

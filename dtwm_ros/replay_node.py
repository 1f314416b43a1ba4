"""``ros2 run dtwm_ros replay BAG``: publish a rosbag2 bag the way ``ros2 bag play`` does.

    ros2 run dtwm_ros replay BAG [--rate R] [--loop] [--clock [HZ]] [--start-offset S]
        [--topics T ...] [--delay S] [--wait-for-subscribers [TIMEOUT]]
        [--qos-profile-overrides-path FILE] [--ros-args ...]

Also ``python -m dtwm_ros.replay_node BAG ...`` (no colcon needed). Semantics, as ``ros2 bag
play``: messages go out on their recorded topics at their bag (receive) time scaled by
``--rate``, as the original serialized bytes (no decode/encode), through publishers with the
recorded offered QoS (reliability, durability, deadline, lifespan, liveliness; history keep-last
10); ``--clock`` publishes ``/clock`` (rosgraph_msgs/Clock, best effort, depth 1) at HZ
(default 40) so ``use_sim_time`` nodes follow the playback time; ``--loop`` replays for ever.
Topics are published under the names stored in the bag; remap with ``--ros-args -r FROM:=TO``.

Additions: ``--wait-for-subscribers`` holds playback until each played topic has a subscriber
(bounded), so a freshly started graph does not miss the first messages to discovery; with a
start offset the last skipped message of each transient-local topic (the task) is published
first; reliable publishers get up to ``--wait-for-all-acked`` ms at the end to deliver the tail.

The scheduling itself (what is due when) is ``dtwm_bags.replay.schedule``; this module sleeps
on a monotonic clock to each absolute due time and publishes.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import threading
import time
from pathlib import Path
from typing import Any

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.utilities import remove_ros_args

from dtwm_bags.reader import BagError, BagReader
from dtwm_bags.replay import (
    NS_PER_S,
    ReplayConfig,
    ReplayError,
    last_per_topic,
    playback_duration,
    schedule,
    topic_selected,
)

CLOCK_TOPIC = "/clock"
PLAYBACK_DEPTH = 10  # rosbag2 replays with the recorded policies but default keep-last history
# Durations rmw reports for "infinite" (Jazzy) and that Foxy-era bags hold; all mean "unset".
_INFINITE_DURATIONS = {
    (9223372036, 854775807), (2147483647, 4294967295), (2147483647, 2147483647), (0, 0),
}


# ----------------------------------------------------------------------------- QoS
def _policy(enum: Any, value: Any, default: Any) -> Any:
    """A rosbags/YAML policy (enum member or name) -> the rclpy policy of the same name."""
    name = getattr(value, "name", str(value)).upper()
    return enum.__members__.get(name, default) if name != "UNKNOWN" else default


def _duration(value: Any) -> Duration | None:
    sec, nsec = int(value.sec), int(value.nsec)
    return None if (sec, nsec) in _INFINITE_DURATIONS else Duration(seconds=sec, nanoseconds=nsec)


def _compatibility(q: Any) -> tuple:
    """The policies that decide publisher/subscriber matching (history and lifespan do not)."""
    return q.reliability, q.durability, q.deadline, q.liveliness, q.liveliness_lease_duration


def playback_qos(recorded: tuple, override: dict | None = None) -> QoSProfile:
    """The profile to publish a topic with, as ``ros2 bag play`` picks it.

    One recorded offer (or several that agree on reliability, durability, deadline and
    liveliness) is reused with keep-last-10 history; no offer or disagreeing offers fall back
    to the ROS default (reliable, volatile). ``override`` (``--qos-profile-overrides-path``
    entry) sets ``history``, ``depth``, ``reliability`` and ``durability`` by name.
    """
    kwargs: dict[str, Any] = {"history": HistoryPolicy.KEEP_LAST, "depth": PLAYBACK_DEPTH}
    if recorded and len({_compatibility(q) for q in recorded}) == 1:
        q = recorded[0]
        kwargs["reliability"] = _policy(ReliabilityPolicy, q.reliability,
                                        ReliabilityPolicy.RELIABLE)
        kwargs["durability"] = _policy(DurabilityPolicy, q.durability, DurabilityPolicy.VOLATILE)
        kwargs["liveliness"] = _policy(LivelinessPolicy, q.liveliness,
                                       LivelinessPolicy.SYSTEM_DEFAULT)
        for name in ("deadline", "lifespan", "liveliness_lease_duration"):
            if (d := _duration(getattr(q, name))) is not None:
                kwargs[name] = d
    for name, enum in (("history", HistoryPolicy), ("reliability", ReliabilityPolicy),
                       ("durability", DurabilityPolicy)):
        if override and name in override:
            if (value := _policy(enum, override[name], None)) is None:
                raise ValueError(f"QoS override {name}: unknown value {override[name]!r}")
            kwargs[name] = value
    if override and "depth" in override:
        kwargs["depth"] = int(override["depth"])
    return QoSProfile(**kwargs)


def load_qos_overrides(path: Path | None) -> dict[str, dict]:
    """``--qos-profile-overrides-path`` YAML (``{topic: {policy: value}}``) -> dict."""
    if path is None:
        return {}
    import yaml

    try:
        data = yaml.safe_load(Path(path).read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"{path}: cannot read QoS overrides ({exc})") from exc
    if not isinstance(data, dict) or not all(isinstance(v, dict) for v in data.values()):
        raise ValueError(f"{path}: QoS overrides must map topic names to policy mappings")
    return {str(k).lstrip("/"): v for k, v in data.items()}


def message_class(msgtype: str, topic: str, bag: Path | str) -> type:
    """``pkg/msg/Name`` -> the generated rclpy class; an error naming bag and topic if absent."""
    pkg, _, name = msgtype.partition("/msg/")
    try:
        return getattr(importlib.import_module(f"{pkg}.msg"), name)
    except (ImportError, AttributeError) as exc:
        raise BagError(bag, f"{topic}: message type {msgtype} is not installed ({exc})") from exc


# ---------------------------------------------------------------------------- node
class ReplayNode(Node):
    """Publishes one bag on a player thread; ``finished`` once the (non-looping) plan is done."""

    def __init__(self, bag: Path | str, config: ReplayConfig, *, wait_for_subscribers: float = 0.0,
                 wait_for_all_acked: float = 5.0, qos_overrides: dict | None = None,
                 node_name: str = "dtwm_replay", **node_kwargs: Any) -> None:
        super().__init__(node_name, **node_kwargs)
        self.config = config
        self.wait_for_subscribers = float(wait_for_subscribers)
        self.wait_for_all_acked = float(wait_for_all_acked)
        self.published: dict[str, int] = {}
        self.clock_ticks = 0
        self.max_lateness = 0.0  # seconds a publish came after its due time, worst case
        self.total_lateness = 0.0  # summed over publishes (mean = total / publishes)
        self.exit_code = 0
        self._stop = threading.Event()
        self._finished = threading.Event()
        self._bag = BagReader(bag)
        try:
            self._setup(qos_overrides or {})
        except BaseException:
            self._bag.close()
            Node.destroy_node(self)  # not ours: the player thread does not exist yet
            raise
        self._thread = threading.Thread(target=self._run, name="dtwm_replay_player", daemon=True)

    def _setup(self, overrides: dict[str, dict]) -> None:
        bag, cfg = self._bag, self.config
        topics = {n: t for n, t in bag.topics.items() if topic_selected(n, cfg.topics)}
        missing = [t for t in cfg.topics if not any(topic_selected(n, (t,)) for n in topics)]
        if missing or not topics:
            raise BagError(bag.path, f"topics {missing or list(cfg.topics)} not in bag "
                                     f"(has {sorted(bag.topics)})")
        start_ns = bag.start_ns + cfg.start_offset_ns
        if bag.end_ns < start_ns:
            raise ReplayError(f"{bag.path}: start offset {cfg.start_offset:g} s is past the end "
                              f"of the bag ({bag.duration_s:.3f} s)")
        self.publishers_by_topic = {
            name: self.create_publisher(message_class(t.msgtype, name, bag.path), name,
                                        playback_qos(t.qos, overrides.get(name.lstrip("/"))))
            for name, t in topics.items()
        }
        self.clock_publisher = None
        if cfg.clock_hz > 0:
            from rosgraph_msgs.msg import Clock

            qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
            self.clock_publisher = self.create_publisher(Clock, CLOCK_TOPIC, qos)
        latched: list = []
        if cfg.start_offset_ns and cfg.replay_latched:
            names = [n for n, t in topics.items() if t.transient_local]
            latched = last_per_topic(bag.records(names, stop_ns=start_ns)) if names else []
        self._events = schedule(lambda s: bag.records(list(topics), start_ns=s),
                                bag.start_ns, cfg, latched)
        last = bag.end_ns
        self.get_logger().info(
            f"playing {bag.path} ({bag.storage}): {sum(t.count for t in topics.values())} "
            f"messages on {len(topics)} topics, {playback_duration(bag.start_ns, last, cfg):.2f} s "
            f"at rate {cfg.rate:g}{', looping' if cfg.loop else ''}"
            f"{f', /clock at {cfg.clock_hz:g} Hz' if cfg.clock_hz else ''}")

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        """Stop the player and wait (bounded) for its thread."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout)

    @property
    def mean_lateness(self) -> float:
        """Mean seconds a publish (message or clock tick) came after its due time."""
        n = sum(self.published.values()) + self.clock_ticks
        return self.total_lateness / n if n else 0.0

    @property
    def finished(self) -> bool:
        return self._finished.is_set()

    def wait_finished(self, timeout: float | None = None) -> bool:
        return self._finished.wait(timeout)

    def destroy_node(self) -> None:
        self.stop()
        self._bag.close()
        super().destroy_node()

    # --------------------------------------------------------------------- player
    def _run(self) -> None:
        try:
            self._await_subscribers()
            self._play()
            self._drain()
        except Exception as exc:  # noqa: BLE001 - the thread must report, not die silently
            if not self._stop.is_set() and rclpy.ok(context=self.context):
                self.get_logger().error(f"replay failed: {exc}")
                self.exit_code = 1
        finally:
            self._finished.set()

    def _await_subscribers(self) -> None:
        deadline = time.monotonic() + self.wait_for_subscribers
        while self.wait_for_subscribers > 0 and not self._stop.is_set():
            waiting = [n for n, p in self.publishers_by_topic.items()
                       if p.get_subscription_count() == 0]
            if not waiting:
                return
            if time.monotonic() >= deadline:
                self.get_logger().warning(f"no subscriber on {waiting} after "
                                          f"{self.wait_for_subscribers:g} s; playing anyway")
                return
            self._stop.wait(0.05)

    def _play(self) -> None:
        from builtin_interfaces.msg import Time

        t0 = time.monotonic() + self.config.delay
        for ev in self._events:
            # Absolute due times: a late publish never shifts the ones after it (no drift).
            due_at = t0 + ev.due
            remaining = due_at - time.monotonic()
            if remaining > 0 and self._stop.wait(remaining):
                return
            if self._stop.is_set():
                return
            late = max(0.0, time.monotonic() - due_at)
            self.max_lateness = max(self.max_lateness, late)
            self.total_lateness += late
            if ev.is_clock:
                sec, nsec = divmod(ev.bag_time_ns, NS_PER_S)
                msg = self.clock_publisher.msg_type(clock=Time(sec=sec, nanosec=nsec))
                self.clock_publisher.publish(msg)
                self.clock_ticks += 1
            else:
                self.publishers_by_topic[ev.topic].publish(ev.data)
                self.published[ev.topic] = self.published.get(ev.topic, 0) + 1

    def _drain(self) -> None:
        if self._stop.is_set() or self.wait_for_all_acked <= 0:
            return
        timeout = Duration(nanoseconds=int(self.wait_for_all_acked * NS_PER_S))
        for name, pub in self.publishers_by_topic.items():
            qos = pub.qos_profile
            if qos.reliability != ReliabilityPolicy.RELIABLE or not pub.get_subscription_count():
                continue
            if not pub.wait_for_all_acked(timeout):
                self.get_logger().warning(
                    f"{name}: not every message acknowledged within {self.wait_for_all_acked:g} s")
        self.get_logger().info(
            f"done: {sum(self.published.values())} messages, {self.clock_ticks} clock ticks, "
            f"lateness mean {self.mean_lateness * 1e3:.2f} ms, worst {self.max_lateness * 1e3:.1f} ms")


# ------------------------------------------------------------------------------ CLI
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="replay", description="Publish a rosbag2 bag with the semantics of ros2 bag play "
        "(bag-time schedule scaled by --rate, original bytes, recorded QoS, optional /clock). "
        "ROS arguments go after --ros-args (e.g. -r /camera/image_raw:=/cam).")
    p.add_argument("bag", type=Path, help="rosbag2 bag directory (mcap or sqlite3)")
    p.add_argument("-r", "--rate", type=float, default=1.0, help="playback speed factor (default 1)")
    p.add_argument("-l", "--loop", action="store_true", help="replay for ever")
    p.add_argument("--clock", type=float, nargs="?", const=40.0, default=0.0, metavar="HZ",
                   help="publish /clock at HZ (default 40 when given)")
    p.add_argument("--start-offset", type=float, default=0.0, metavar="S",
                   help="start S seconds after the bag's first message")
    p.add_argument("--topics", nargs="+", default=[], metavar="T", help="play only these topics")
    p.add_argument("-d", "--delay", type=float, default=0.0, metavar="S",
                   help="wait S seconds before playing")
    p.add_argument("--wait-for-subscribers", type=float, nargs="?", const=10.0, default=0.0,
                   metavar="TIMEOUT", help="hold playback until every topic has a subscriber "
                   "(at most TIMEOUT s, default 10 when given)")
    p.add_argument("--wait-for-all-acked", type=float, default=5000.0, metavar="MS",
                   help="at the end, wait up to MS ms for reliable subscribers' acks (0: don't)")
    p.add_argument("--qos-profile-overrides-path", type=Path, default=None, metavar="FILE",
                   help="YAML {topic: {reliability, durability, history, depth}}")
    p.add_argument("--no-latched", action="store_true", help="with --start-offset, do not "
                   "republish the last skipped transient-local message of each topic")
    return p


def _config(parser: argparse.ArgumentParser, args: argparse.Namespace) -> ReplayConfig:
    try:
        return ReplayConfig(rate=args.rate, loop=args.loop, start_offset=args.start_offset,
                            clock_hz=args.clock, topics=tuple(args.topics), delay=args.delay,
                            replay_latched=not args.no_latched)
    except ReplayError as exc:
        parser.error(str(exc))
        raise  # parser.error exits; keeps type checkers calm


def main(args: list[str] | None = None) -> int:
    """Entry point; ``args`` like ``sys.argv`` (program name first, ``--ros-args`` allowed)."""
    argv = list(sys.argv if args is None else args)
    parser = build_parser()
    opts = parser.parse_args(remove_ros_args(argv)[1:])
    config = _config(parser, opts)
    rclpy.init(args=argv)
    node = None
    code = 0
    try:
        node = ReplayNode(opts.bag, config, wait_for_subscribers=opts.wait_for_subscribers,
                          wait_for_all_acked=opts.wait_for_all_acked / 1e3,
                          qos_overrides=load_qos_overrides(opts.qos_profile_overrides_path))
        node.start()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok() and not node.finished:
            executor.spin_once(timeout_sec=0.1)
        code = node.exit_code
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (BagError, ReplayError, ValueError) as exc:
        print(f"replay: error: {exc}", file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())

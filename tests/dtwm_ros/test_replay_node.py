"""The replay executable against a real ROS graph (rclpy + Fast DDS in this process).

A short converted episode is replayed by ``python -m dtwm_ros.replay_node`` in a subprocess
(and once by ``ReplayNode`` in this process) and received here with raw subscriptions, so the
received bytes can be compared with the bag's. ``ROS_DOMAIN_ID`` is unique per test process
(tests/conftest.py); every wait is bounded and every context is shut down.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from dtwm_bags.reader import BagReader  # noqa: E402
from dtwm_bags.replay import ReplayConfig  # noqa: E402

pytestmark = pytest.mark.timeout(90)
ROOT = Path(__file__).resolve().parents[2]




def short_synth_episode(root: Path) -> Path:
    """The bag tests' 49-frame synthetic episode (tests/bags/conftest.py), loaded by path:
    both test folders are ``__init__``-free, so ``import conftest`` would get the root one."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("_bag_conftest", ROOT / "tests/bags/conftest.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.short_synth_episode(root)


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> Path:
    from dtwm_bags.convert import convert_episode

    root = tmp_path_factory.mktemp("replay")
    out = root / "bag"
    convert_episode(short_synth_episode(root), out)
    return out


@pytest.fixture()
def ros_context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


def bag_records(bag: Path) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = {}
    with BagReader(bag) as r:
        for rec in r.records():
            out.setdefault(rec.topic, []).append(rec.data)
    return out


class Receiver:
    """Raw subscriptions on every bag topic (+ /clock) of one node; arrival times kept."""

    def __init__(self, ctx, bag: Path, camera_reliable: bool = True) -> None:
        from rclpy.executors import SingleThreadedExecutor
        from rosgraph_msgs.msg import Clock

        from dtwm_ros.replay_node import message_class

        self.node = rclpy.create_node("replay_test_receiver", context=ctx)
        self.got: dict[str, list[tuple[float, bytes]]] = {}
        self.clock: list[int] = []
        with BagReader(bag) as r:
            topics = r.topics
        for name, info in topics.items():
            qos = QoSProfile(depth=200)
            if info.transient_local:
                qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
            if name == "/camera/image_raw" and not camera_reliable:
                qos.reliability = ReliabilityPolicy.BEST_EFFORT
            self.node.create_subscription(message_class(info.msgtype, name, bag), name,
                                          self._cb(name), qos, raw=True)
        self.node.create_subscription(
            Clock, "/clock", lambda m: self.clock.append(m.clock.sec * 10**9 + m.clock.nanosec),
            QoSProfile(depth=200, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.executor = SingleThreadedExecutor(context=ctx)
        self.executor.add_node(self.node)

    def _cb(self, name):
        return lambda data: self.got.setdefault(name, []).append((time.monotonic(), data))

    def spin_until(self, done, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if done():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return done()

    def data(self, topic: str) -> list[bytes]:
        return [d for _, d in self.got.get(topic, [])]

    def offered(self, topic: str):
        return [i.qos_profile for i in self.node.get_publishers_info_by_topic(topic)]

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()


def start_replay(bag: Path, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "dtwm_ros.replay_node", str(bag),
           "--wait-for-subscribers", "20", "--delay", "0.5", *extra]
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)


def stop(proc: subprocess.Popen) -> str:
    if proc.poll() is None:
        proc.kill()
    out, _ = proc.communicate(timeout=10)
    return out


def test_replay_publishes_every_message_with_original_bytes(bag, ros_context, tmp_path):
    want = bag_records(bag)
    rx = Receiver(ros_context, bag)
    # A reliable writer keeping the last 10 messages overwrites unacknowledged ones when the
    # receiving process is starved (the full suite on 2 cores: 44-46 of 49 frames arrived), and
    # a player that was stalled catches up in a burst (CI: worst lateness 323 ms, about 20
    # messages per topic at rate 2, and one of 49 was lost on each depth-10 side stream). A
    # history deeper than the bag on every streamed topic tests delivery and bytes, not the
    # machine's load.
    overrides = tmp_path / "qos.yaml"
    overrides.write_text("".join(f"{t}:\n  depth: 100\n" for t in want if t != "/task"))
    proc = start_replay(bag, "--rate", "2", "--clock", "100", "--qos-profile-overrides-path", str(overrides))
    offered = {}
    try:
        def done():
            if "/camera/image_raw" in rx.got and not offered:
                offered.update({t: rx.offered(t) for t in ("/camera/image_raw", "/task")})
            return proc.poll() is not None and all(len(rx.got.get(t, ())) == len(v)
                                                   for t, v in want.items())

        finished = rx.spin_until(done, timeout=40)
        rx.spin_until(lambda: False, timeout=0.2)  # anything still in flight
        log = stop(proc)
        assert finished, f"replay did not deliver everything: {_counts(rx)}\n{log}"
        assert proc.returncode == 0, log
        for topic, data in want.items():
            got = rx.data(topic)
            assert len(got) == len(data), topic
            # same messages, same order, same bytes (up to the transport's 4-byte padding)
            assert all(map(same_payload, got, data)), topic
        # recorded QoS offered: reliable camera, transient-local task
        (cam,) = offered["/camera/image_raw"]
        (task,) = offered["/task"]
        assert cam.reliability == ReliabilityPolicy.RELIABLE
        assert task.durability == DurabilityPolicy.TRANSIENT_LOCAL
        # rate 2: the frames (1.6 s of bag time) take about half as long on the wall
        arrivals = [t for t, _ in rx.got["/camera/image_raw"]]
        with BagReader(bag) as r:
            span, start, end = r.duration_s, r.start_ns, r.end_ns
        assert arrivals[-1] - arrivals[0] > 0.8 * span / 2
        assert rx.clock and rx.clock == sorted(rx.clock)
        assert start <= rx.clock[0] and rx.clock[-1] <= end
    finally:
        stop(proc)
        rx.close()


def test_loop_restarts_and_sigint_exits_cleanly(bag, ros_context, tmp_path):
    want = bag_records(bag)
    frames = len(want["/camera/image_raw"])
    rx = Receiver(ros_context, bag)
    # At a restart the next pass's first frame is due with the last pass's last one, and the
    # player reopens the bag in between, so the frames after it go out in a burst: a starved
    # receiver (two loaded CI cores) lost that first frame from a depth-10 reliable history. A
    # history deeper than a pass, as in the full-delivery test, tests the loop, not the load.
    overrides = tmp_path / "qos.yaml"
    overrides.write_text("".join(f"{t}:\n  depth: 100\n" for t in want if t != "/task"))
    proc = start_replay(bag, "--rate", "4", "--loop", "--start-offset", "0.5",
                        "--qos-profile-overrides-path", str(overrides))
    try:
        assert rx.spin_until(lambda: len(rx.got.get("/camera/image_raw", ())) > frames, 40), \
            f"no second pass: {_counts(rx)}\n{stop(proc)}"
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=15)
        log = stop(proc)
        assert proc.returncode == 0, log
        stamps = [_stamp_ns(d) for d in rx.data("/camera/image_raw")]
        with BagReader(bag) as r:
            start = r.start_ns + 500_000_000
        assert min(stamps) >= start  # the offset skipped the first half second
        backs = [i for i in range(1, len(stamps)) if stamps[i] < stamps[i - 1]]
        assert backs, "stamps never jumped back: no loop restart"
        per_pass = backs[0]
        assert stamps[:per_pass] == stamps[per_pass:2 * per_pass] or len(stamps) < 2 * per_pass
        # the task was recorded before the offset; it is still published (transient local)
        assert rx.data("/task") and same_payload(rx.data("/task")[0], want["/task"][0])
    finally:
        stop(proc)
        rx.close()


def test_in_process_node_with_qos_override_and_topic_filter(bag, ros_context):

    from dtwm_ros.replay_node import ReplayNode

    cfg = ReplayConfig(rate=4.0, topics=("camera/image_raw", "glove/left/pressure"))
    # the glove's reliable writer keeps the whole bag: at rate 4 a stalled spin would otherwise
    # let a depth-10 history overwrite unacknowledged messages (the full-delivery test's reason)
    node = ReplayNode(bag, cfg, wait_for_subscribers=10.0, context=ros_context,
                      qos_overrides={"camera/image_raw": {"reliability": "best_effort"},
                                     "glove/left/pressure": {"depth": 100}})
    rx = Receiver(ros_context, bag, camera_reliable=False)
    rx.executor.add_node(node)
    want = bag_records(bag)
    try:
        assert set(node.publishers_by_topic) == {"/camera/image_raw", "/glove/left/pressure"}
        node.start()
        assert rx.spin_until(lambda: node.finished, 30)
        assert node.exit_code == 0
        n = len(want["/camera/image_raw"])
        assert node.published == {"/camera/image_raw": n, "/glove/left/pressure": n}
        (cam,) = rx.offered("/camera/image_raw")
        assert cam.reliability == ReliabilityPolicy.BEST_EFFORT  # the override applied
        assert rx.spin_until(lambda: len(rx.data("/glove/left/pressure")) == n, 10), _counts(rx)
        assert all(map(same_payload, rx.data("/glove/left/pressure"), want["/glove/left/pressure"]))
        cams = rx.data("/camera/image_raw")
        assert cams and all(any(same_payload(c, w) for w in want["/camera/image_raw"]) for c in cams)
        assert "/task" not in rx.got and not rx.clock
    finally:
        rx.executor.remove_node(node)
        node.destroy_node()
        rx.close()


def test_missing_bag_exits_2_naming_it(tmp_path):
    missing = tmp_path / "no_bag"
    cmd = [sys.executable, "-m", "dtwm_ros.replay_node", str(missing)]
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "replay: error" in out.stderr and str(missing) in out.stderr


@pytest.mark.parametrize("argv, expect", [(["--rate", "0"], "rate must be"),
                                          (["--clock", "-1"], "clock_hz must be")])
def test_bad_options_are_refused_by_the_parser(bag, argv, expect, capsys):
    from dtwm_ros.replay_node import _config, build_parser

    parser = build_parser()
    with pytest.raises(SystemExit) as exit_:
        _config(parser, parser.parse_args([str(bag), *argv]))
    assert exit_.value.code == 2 and expect in capsys.readouterr().err


def test_bad_topics_or_offset_name_the_problem(bag, ros_context):
    from dtwm_bags.reader import BagError
    from dtwm_bags.replay import ReplayError
    from dtwm_ros.replay_node import ReplayNode

    with pytest.raises(BagError, match="nope.*not in bag"):
        ReplayNode(bag, ReplayConfig(topics=("nope",)), context=ros_context)
    with pytest.raises(ReplayError, match="past the end"):
        ReplayNode(bag, ReplayConfig(start_offset=99.0), context=ros_context)


def same_payload(received: bytes, original: bytes) -> bool:
    """Fast DDS pads a serialized payload with zeros to a multiple of 4 bytes (CDR alignment)
    on the wire, so a subscriber sees the published bytes plus up to 3 zero bytes."""
    pad = received[len(original):]
    return received[:len(original)] == original and len(pad) == (-len(original)) % 4 \
        and pad == bytes(len(pad))


def _stamp_ns(data: bytes) -> int:
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import Image

    h = deserialize_message(data, Image).header
    return h.stamp.sec * 10**9 + h.stamp.nanosec


def _counts(rx: Receiver) -> dict[str, int]:
    return {t: len(v) for t, v in rx.got.items()}


def test_replay_plays_a_compressed_camera_bag(tmp_path, ros_context):
    """``dtwm bag --camera-format jpeg``: replay publishes sensor_msgs/CompressedImage on
    /camera/image_raw/compressed, each decoding to a 640x480 frame with the bag's stamp."""
    from sensor_msgs.msg import CompressedImage

    from dtwm_bags.convert import convert_episode
    from dtwm_msg_adapters.image import compressed_to_rgb
    from dtwm_msg_adapters.types import stamp_to_ns

    out = tmp_path / "jpeg_bag"
    convert_episode(short_synth_episode(tmp_path), out, camera_format="jpeg")
    want = bag_records(out)
    assert "/camera/image_raw" not in want and "/camera/image_raw/compressed" in want
    node = rclpy.create_node("compressed_receiver", context=ros_context)
    got = []
    node.create_subscription(CompressedImage, "/camera/image_raw/compressed", got.append,
                             QoSProfile(depth=100))
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    proc = start_replay(out)
    try:
        deadline = time.monotonic() + 40
        n = len(want["/camera/image_raw/compressed"])
        while time.monotonic() < deadline and len(got) < n:
            ex.spin_once(timeout_sec=0.05)
        log = stop(proc)
        assert len(got) == n, log
        with BagReader(out) as r:
            stamps = [rec.bag_time_ns for rec in r.records()
                      if rec.topic == "/camera/image_raw/compressed"]
        assert [stamp_to_ns(m.header.stamp) for m in got] == stamps
        assert "jpeg" in got[0].format
        assert compressed_to_rgb(got[0]).shape == (480, 640, 3)
    finally:
        stop(proc)
        ex.shutdown(timeout_sec=1.0)
        node.destroy_node()

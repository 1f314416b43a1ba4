"""How many frames of a looped 30 Hz 640x480 replay reach a reliable camera subscriber, by minute,
with Fast DDS's stock settings or config/fastdds_camera.xml on the subscriber (issue #29).

    .venv/bin/python tools/reliable_camera_replay.py --minutes 10 --setting stock
    .venv/bin/python tools/reliable_camera_replay.py --minutes 10 --setting profile

No model: ``replay BAG --loop`` (stock settings, the soak's synthetic bag) publishes into a bare
rclpy subscriber with the predictor's default camera QoS (reliable, keep last 5, volatile) that
counts the frames missing between consecutive stamps. Session 26, this 2-core machine: stock,
15,487 received and 3,095 missing, all from minute 3 to 7 (590, 796, 760, 757, 192); the profile,
18,609 received and none missing.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

from dtwm_ros.dds_profile import FASTDDS_ENV, package_profile

ROOT = Path(__file__).resolve().parents[1]


class _Counter:
    """Camera frames received, and those missing between consecutive stamps, by minute."""

    def __init__(self, hz: float):
        self.hz, self.received, self.missed = hz, 0, {}
        self.last: float | None = None
        self.t0: float | None = None

    def __call__(self, msg) -> None:
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.received += 1
        self.t0 = time.monotonic() if self.t0 is None else self.t0
        if self.last is not None and t > self.last:  # a jump back is the next loop pass
            gap = round((t - self.last) * self.hz) - 1
            if gap > 0:
                minute = int((time.monotonic() - self.t0) // 60)
                self.missed[minute] = self.missed.get(minute, 0) + gap
        self.last = t


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--setting", choices=("stock", "profile"), default="stock",
                    help="the subscriber's Fast DDS settings (the replay keeps the stock ones)")
    args = ap.parse_args(argv)
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
    replay_env = {k: v for k, v in os.environ.items() if k != FASTDDS_ENV}
    if args.setting == "profile":
        os.environ[FASTDDS_ENV] = str(package_profile())
    else:
        os.environ.pop(FASTDDS_ENV, None)
    sys.path.insert(0, str(ROOT))
    import rclpy
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Image

    from benchmarks.node_soak import _make_bag

    bag = _make_bag(900)
    rclpy.init(args=[])
    node = rclpy.create_node("reliable_camera_counter")
    count = _Counter(30.0)
    node.create_subscription(Image, "camera/image_raw", count, QoSProfile(
        depth=5, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE))
    player = subprocess.Popen([sys.executable, "-m", "dtwm_ros.replay_node", str(bag), "--loop"],
                              cwd=ROOT, env=replay_env, stdout=subprocess.DEVNULL)
    try:
        end = time.monotonic() + args.minutes * 60 + 10  # the replay's start-up
        while time.monotonic() < end and player.poll() is None:
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        player.terminate()
        player.wait(10)
        node.destroy_node()
        rclpy.try_shutdown()
    print(f"setting {args.setting}: {count.received} frames received, "
          f"{sum(count.missed.values())} missing; by minute {count.missed or 'none'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

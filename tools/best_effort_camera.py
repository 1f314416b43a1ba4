"""How many best-effort 640x480 rgb8 frames at 30 Hz reach a subscriber in another process,
with Fast DDS's stock settings and with config/fastdds_camera.xml (issue #28).

    .venv/bin/python tools/best_effort_camera.py --trials 2

Prints, per setting and trial, frames sent and received (no model involved). The subscriber
only counts; the publisher is a plain rclpy node with stock settings unless the setting puts
the profile on both sides.
"""

from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
import time
from pathlib import Path

PROFILE = Path(__file__).resolve().parents[1] / "config" / "fastdds_camera.xml"
SETTINGS = {  # name -> (subscriber env, publisher env)
    "stock": ({}, {}),
    "profile on the subscriber": ({"FASTRTPS_DEFAULT_PROFILES_FILE": str(PROFILE)}, {}),
    "profile on both": ({"FASTRTPS_DEFAULT_PROFILES_FILE": str(PROFILE)},
                        {"FASTRTPS_DEFAULT_PROFILES_FILE": str(PROFILE)}),
}


def _role(role: str, seconds: float) -> None:
    import numpy as np
    import rclpy
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Image

    rclpy.init()
    node = rclpy.create_node(f"best_effort_{role}")
    if role == "sub":
        got = [0]
        node.create_subscription(Image, "cam", lambda m: got.__setitem__(0, got[0] + 1),
                                 qos_profile_sensor_data)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        print(got[0], flush=True)
        return
    pub = node.create_publisher(Image, "cam", qos_profile_sensor_data)
    msg = Image(height=480, width=640, encoding="rgb8", step=640 * 3)
    msg.data = np.random.default_rng(0).integers(0, 255, 480 * 640 * 3, np.uint8).tobytes()
    time.sleep(2.0)  # discovery
    sent, start = 0, time.monotonic()
    while time.monotonic() - start < seconds:
        pub.publish(msg)
        sent += 1
        time.sleep(max(0.0, start + sent / 30.0 - time.monotonic()))
    print(sent, flush=True)


def _trial(sub_env: dict, pub_env: dict, seconds: float) -> tuple[int, int]:
    domain = str(random.randint(100, 200))
    me = [sys.executable, __file__, "--role"]
    sub = subprocess.Popen(me + ["sub", "--seconds", str(seconds + 4)], stdout=subprocess.PIPE,
                           text=True, env=dict(os.environ, ROS_DOMAIN_ID=domain, **sub_env))
    time.sleep(1.0)
    pub = subprocess.run(me + ["pub", "--seconds", str(seconds)], capture_output=True, text=True,
                         env=dict(os.environ, ROS_DOMAIN_ID=domain, **pub_env), check=True)
    got, _ = sub.communicate(timeout=seconds + 30)
    return int(pub.stdout.split()[-1]), int(got.split()[-1])


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=2)
    p.add_argument("--seconds", type=float, default=5.0)
    p.add_argument("--role", choices=("sub", "pub"), help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.role:
        _role(args.role, args.seconds)
        return 0
    for name, (sub_env, pub_env) in SETTINGS.items():
        for t in range(args.trials):
            sent, got = _trial(sub_env, pub_env, args.seconds)
            print(f"{name:28s} trial {t + 1}: {got:4d} of {sent} frames received", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

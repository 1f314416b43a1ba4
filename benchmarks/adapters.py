"""Adapter throughput for one 640x480 rgb8 camera frame (frames/s), rclpy messages.

    .venv/bin/python benchmarks/adapters.py [--seconds 0.5]

Cases: message -> array without copy (a read-only view) and with copy, array -> message through
the builder's fast path, and, for reference, the generated constructor fed ``bytes`` and a numpy
array (the path the builder avoids), bgr8 decoding, and the rosbags backend.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from dtwm_msg_adapters import image
from dtwm_msg_adapters.types import ros_types, rosbags_types


def rate(fn, seconds: float, min_iter: int = 3) -> tuple[float, float]:
    """(frames/s, ms/frame) of ``fn`` over at least ``seconds`` and ``min_iter`` calls."""
    fn()  # warm up
    n, start = 0, time.perf_counter()
    while True:
        fn()
        n += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds and n >= min_iter:
            return n / elapsed, 1e3 * elapsed / n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=0.5, help="time per case")
    args = parser.parse_args()
    rgb = np.random.default_rng(0).integers(0, 256, (480, 640, 3), dtype=np.uint8)
    ros, bags = ros_types(), rosbags_types()
    msg = image.rgb_to_image(rgb, types=ros)
    bgr = image.rgb_to_image(rgb, "bgr8", types=ros)
    bag_msg = image.rgb_to_image(rgb, types=bags)
    flat = rgb.reshape(-1)
    cases = [
        ("rclpy  msg -> array, no copy (image_to_rgb)", lambda: image.image_to_rgb(msg)),
        ("rclpy  msg -> array, copy", lambda: image.image_to_rgb(msg, copy=True)),
        ("rclpy  bgr8 msg -> RGB array, copy", lambda: image.image_to_rgb(bgr, copy=True)),
        ("rclpy  rgb8 array -> bgr8 msg", lambda: image.rgb_to_image(rgb, "bgr8", types=ros)),
        ("rclpy  array -> msg (rgb_to_image)", lambda: image.rgb_to_image(rgb, types=ros)),
        ("rclpy  array -> msg, Image(data=bytes) [reference]",
         lambda: ros.Image(height=480, width=640, encoding="rgb8", step=1920, data=rgb.tobytes())),
        ("rclpy  array -> msg, Image(data=ndarray) [reference]",
         lambda: ros.Image(height=480, width=640, encoding="rgb8", step=1920, data=flat)),
        ("rosbags msg -> array, no copy", lambda: image.image_to_rgb(bag_msg)),
        ("rosbags msg -> array, copy", lambda: image.image_to_rgb(bag_msg, copy=True)),
        ("rosbags array -> msg", lambda: image.rgb_to_image(rgb, types=bags)),
    ]
    check = os.environ.get("ROS_PYTHON_CHECK_FIELDS", "")
    print(f"640x480 rgb8, numpy {np.__version__}, ROS_PYTHON_CHECK_FIELDS={check!r}")
    for name, fn in cases:
        fps, ms = rate(fn, args.seconds, min_iter=3)
        print(f"  {name:<55s} {fps:12,.0f} frames/s  {ms:9.4f} ms/frame")


if __name__ == "__main__":
    main()

"""Soak the predictor node: replay a synthetic bag on --loop into it and measure.

    python benchmarks/node_soak.py --minutes 5

Starts ``predictor`` (bundled model) and ``replay BAG --loop`` as separate processes, records
the outputs in this process, and prints: predictions, latency (window complete -> last frame
published, from the node's own diagnostics) median / p90 / max, windows dropped, and the
predictor process's resident memory: its peak (VmHWM) and how it evolved (first vs last minute),
so a leak shows as growth rather than hiding in one number.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np


def _rss_kb(pid: int, field: str = "VmRSS") -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=5.0)
    ap.add_argument("--frames", type=int, default=150, help="frames of the looped episode")
    ap.add_argument("--steps", type=int, default=30, help="denoising steps per prediction")
    args = ap.parse_args(argv)
    os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))

    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from dtwm_bags.convert import convert_episode
    from dtwm_data import keys
    from dtwm_data.synth import SynthConfig, synthesize_corpus
    from dtwm_ros.prediction_recorder import PredictionRecorder

    work = Path(tempfile.mkdtemp(prefix="dtwm_soak_"))
    (ep,) = synthesize_corpus(work / "corpus", config=SynthConfig(episodes=1, seed=5,
                                                                 frames=(args.frames, args.frames)))
    bag = work / "bag"
    convert_episode(ep, bag)
    py = sys.executable
    node = subprocess.Popen([py, "-m", "dtwm_ros.predictor_node", "--ros-args", "-p",
                             f"num_inference_steps:={args.steps}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    rec = PredictionRecorder(keep_frames=False)
    # On --loop the stamps repeat every pass, so predictions are counted from the diagnostics
    # arrays themselves (one per prediction), not by t_K.
    from diagnostic_msgs.msg import DiagnosticArray

    from dtwm_msg_adapters.diagnostics import read_diagnostics

    per_prediction = []

    def on_diag(msg):
        statuses = read_diagnostics(msg)
        if keys.DIAG_LEFT in statuses:
            per_prediction.append(statuses[keys.DIAG_PREDICTOR])

    rec.create_subscription(DiagnosticArray, keys.TOPIC_DIAGNOSTICS, on_diag, 50)
    ex = SingleThreadedExecutor()
    ex.add_node(rec)
    threading.Thread(target=ex.spin, daemon=True).start()
    time.sleep(8.0)  # model load
    player = subprocess.Popen([py, "-m", "dtwm_ros.replay_node", str(bag), "--loop"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rss, t0 = [], time.monotonic()
    try:
        while time.monotonic() - t0 < args.minutes * 60:
            time.sleep(5.0)
            if node.poll() is not None:
                print("predictor exited early", node.returncode)
                return 1
            rss.append((time.monotonic() - t0, _rss_kb(node.pid)))
        peak = _rss_kb(node.pid, "VmHWM")
    finally:
        player.terminate()
        node.terminate()
        player.wait(10)
        node.wait(30)
        ex.shutdown()
        rclpy.try_shutdown()
    lat = np.array([st.number(keys.DIAG_KEY_LATENCY) for st in per_prediction])
    dropped = max((st.number(keys.DIAG_KEY_WINDOWS_DROPPED) for st in per_prediction), default=0)
    first = np.mean([k for t, k in rss if t <= 60]) / 1024
    last = np.mean([k for t, k in rss if t >= rss[-1][0] - 60]) / 1024
    print(f"soak {args.minutes:g} min, {args.steps} steps: {len(per_prediction)} predictions, "
          f"{len(rec.complete())} distinct t_K received complete (36 frames + plan + diagnostics)")
    if len(lat):
        print(f"latency ms: median {np.median(lat):.0f}, p90 {np.percentile(lat, 90):.0f}, "
              f"max {lat.max():.0f}; windows dropped {dropped:.0f}")
    stages = {}
    for st in per_prediction:
        for key, value in st.values.items():
            if key.startswith("timing/"):
                stages.setdefault(key[7:], []).append(float(value))
    if stages:
        print("model stages, median ms: " + ", ".join(
            f"{k} {np.median(v):.0f}" for k, v in stages.items()))
    print(f"predictor RSS: peak {peak / 1024:.0f} MiB; mean first minute {first:.0f} MiB, "
          f"last minute {last:.0f} MiB (growth {last - first:+.0f} MiB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Episode -> bag conversion throughput and bag size, bag read-back, and replay timing.

    .venv/bin/python benchmarks/bags.py [--frames 300] [--replay-seconds 5]

Synthesizes one episode (``dtwm_data.synth``, 640x480) and converts it with each storage and
compression, printing frames/s (episode decode included) and bytes per frame; then reads each
bag back (frames/s of records and of full decoding to arrays); then replays the mcap bag in
this process with ``ReplayNode`` (no subscriber) and prints how late publishes came after their
due times (the scheduler sleeps to absolute due times, so lateness does not accumulate).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from dtwm_bags.convert import convert_episode
from dtwm_bags.reader import BagReader, read_bag_episode
from dtwm_data.synth import SynthConfig, synthesize_corpus

CASES = (("mcap", "none"), ("mcap", "zstd"), ("sqlite3", "none"), ("sqlite3", "zstd"))


def bench_conversion(episode: Path, out: Path) -> dict[str, Path]:
    bags = {}
    print(f"{'storage':8} {'compr':5} {'frames/s':>9} {'kB/frame':>9} {'MB':>8}")
    for storage, compression in CASES:
        bag = out / f"{storage}_{compression}"
        s = convert_episode(episode, bag, storage=storage, compression=compression)
        bags[f"{storage}/{compression}"] = bag
        print(f"{storage:8} {compression:5} {s.frames_per_second:9.1f} "
              f"{s.bytes_per_frame / 1e3:9.1f} {s.size_bytes / 1e6:8.1f}")
    return bags


def bench_reading(bags: dict[str, Path], frames: int) -> None:
    print(f"\n{'bag':13} {'records frames/s':>17} {'decoded frames/s':>17}")
    for name, bag in bags.items():
        t = time.perf_counter()
        with BagReader(bag) as r:
            n = sum(1 for _ in r.records())
        raw = time.perf_counter() - t
        t = time.perf_counter()
        read_bag_episode(bag)
        full = time.perf_counter() - t
        assert n == 5 * frames + 1
        print(f"{name:13} {frames / raw:17.1f} {frames / full:17.1f}")


def bench_replay(bag: Path, seconds: float) -> None:
    import rclpy

    from dtwm_bags.replay import ReplayConfig
    from dtwm_ros.replay_node import ReplayNode

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        with BagReader(bag) as r:
            rate = max(1.0, r.duration_s / seconds)
        node = ReplayNode(bag, ReplayConfig(rate=rate, clock_hz=100.0), context=ctx,
                          wait_for_all_acked=0.0)
        t = time.perf_counter()
        node.start()
        node.wait_finished(timeout=10 * seconds + 30)
        wall = time.perf_counter() - t
        n = sum(node.published.values())
        print(f"\nreplay at rate {rate:.2f}: {n} messages + {node.clock_ticks} clock ticks in "
              f"{wall:.2f} s; publish lateness mean {node.mean_lateness * 1e3:.2f} ms, "
              f"worst {node.max_lateness * 1e3:.2f} ms")
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300, help="episode length (>= 49)")
    parser.add_argument("--replay-seconds", type=float, default=5.0,
                        help="wall time of the replay run (0 skips it)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cfg = SynthConfig(episodes=1, seed=0, frames=(args.frames, args.frames))
        (episode,) = synthesize_corpus(tmp / "corpus", config=cfg)
        print(f"episode: {args.frames} frames, 640x480\n")
        bags = bench_conversion(episode, tmp)
        bench_reading(bags, args.frames)
        if args.replay_seconds > 0:
            bench_replay(bags["mcap/none"], args.replay_seconds)


if __name__ == "__main__":
    main()

"""Timings of the data layer's per-clip work: skeleton render, centroid recovery, latent
reduction, region positions, gap filling, channel conversion and contact, and reading one
episode (with the cheap and the full video frame-count check).

    .venv/bin/python experiments/studies/bench_data_layer.py [--frames 49] [--hw 320 432] \
        [--episode-frames 300]

Prints the median of ``--repeat`` runs per step, in milliseconds.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from dtwm_data import channels, keys, maps
from dtwm_data.episode import read_episode
from dtwm_data.joints import fill_gaps
from dtwm_data.skeleton import Pinhole, hand_centroids, latent_reduce, region_positions, render_skeletons
from dtwm_data.video_io import write_video


def _timed(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)) * 1e3, out


def _joints(t, rng):
    base = np.array([[-0.004, 0.0, 0.5], [0.004, 0.0, 0.5]])  # (2, 3)
    return base[None, :, None, :] + rng.normal(0, 0.002, (t, 2, keys.NUM_JOINTS, 3))


def _write_episode(root: Path, t: int, rng) -> Path:
    ep = root / "Home" / "bench_task" / "20240501_101500_000"
    ep.mkdir(parents=True)
    raw = rng.integers(0, 136, size=(t, 2, keys.RAW_CHANNELS))
    grids = {}
    for i, h in enumerate(keys.HANDS):
        cm = maps.cell_channel_grid(h)
        g = np.full((t, 21, 21), np.nan, dtype=np.float32)
        g[:, cm >= 0] = raw[:, i, cm[cm >= 0]] / 135.0
        grids[keys.KEY_GRID[h]] = g
    np.savez(ep / keys.PRESSURE_GRIDS, **grids, num_frames=np.array(t))
    with open(ep / keys.JQ_PRESSURE, "w") as f:
        for i in range(t):
            row = {"ts": 1.7e9 + i / 30, "frame_index": i, "sensor_left": raw[i, 0].tolist(),
                   "sensor_right": raw[i, 1].tolist(), "quat_left": [1, 0, 0, 0]}
            f.write(json.dumps(row) + "\n")
    joints = _joints(t, rng)
    with open(ep / keys.WILOR_HANDS, "w") as f:
        for i in range(t):
            row = {"left_pos": joints[i, 0].tolist(), "right_pos": joints[i, 1].tolist()}
            f.write(json.dumps(row) + "\n")
    write_video(ep / keys.CHEST_VIDEO, (np.full((keys.CAMERA_H, keys.CAMERA_W, 3), i % 255, np.uint8)
                                        for i in range(t)), 30.0, hw=(keys.CAMERA_H, keys.CAMERA_W))
    return ep


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=keys.CLIP_FRAMES)
    ap.add_argument("--hw", type=int, nargs=2, default=(keys.CACHE_H, keys.CACHE_W))
    ap.add_argument("--episode-frames", type=int, default=300)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    cam, hw, t = Pinhole.wilor_default(), tuple(args.hw), args.frames
    joints = _joints(t, rng)
    valid = rng.random((t, 2)) > 0.1
    pressure = rng.random((t, 2, 21, 21)).astype(np.float32)
    rows = []

    def bench(name, fn):
        ms, out = _timed(fn, args.repeat)
        rows.append((name, ms))
        return out

    render = bench(f"render_skeletons {t} frames {hw[0]}x{hw[1]}",
                   lambda: render_skeletons(joints, valid, cam, hw))
    cen, cv = bench("hand_centroids", lambda: hand_centroids(render))
    bench("latent_reduce", lambda: latent_reduce(cen, cv))
    bench("region_positions", lambda: region_positions(joints, valid, cam, hw))
    bench("fill_gaps (T, 2)", lambda: fill_gaps(joints, valid))
    bench("pressure_to_channels", lambda: channels.pressure_to_channels(pressure))
    bench("pressure_contact", lambda: channels.pressure_contact(pressure))
    with tempfile.TemporaryDirectory() as tmp:
        n = args.episode_frames
        ep = _write_episode(Path(tmp), n, rng)
        bench(f"read_episode {n} frames, quick video check", lambda: read_episode(ep))
        bench(f"read_episode {n} frames, full video decode",
              lambda: read_episode(ep, full_video_check=True))
        e = read_episode(ep, check_video=False)
        start, stop = max(0, n - keys.CLIP_FRAMES), n
        bench(f"read_frames [{start}, {stop}) at 640x480", lambda: e.read_frames(start, stop))
    width = max(len(r[0]) for r in rows)
    for name, ms in rows:
        print(f"{name:<{width}}  {ms:9.2f} ms")


if __name__ == "__main__":
    main()

"""How long `dtwm synth` takes, and where the time goes.

    .venv/bin/python experiments/studies/synth_speed.py [--episodes 20] [--workers 1 2]

Prints, per worker count, wall and CPU seconds for the whole corpus and frames per second, then
a per-stage split of one episode (simulation, JSON/npz files, drawing, video encoding).
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

from dtwm_data import keys
from dtwm_data.synth import (
    SynthConfig,
    plan_corpus,
    simulate_episode,
    synthesize_corpus,
    write_episode,
)
from dtwm_data.video_io import open_writer


def _cpu() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def corpus_timing(episodes: int, workers: int) -> None:
    cfg = SynthConfig(episodes=episodes, workers=workers)
    frames = sum(p.num_frames for p in plan_corpus(cfg))
    with tempfile.TemporaryDirectory() as tmp:
        w0, c0 = time.perf_counter(), _cpu()
        synthesize_corpus(Path(tmp) / "corpus", config=cfg)
        wall, cpu = time.perf_counter() - w0, _cpu() - c0
    print(f"{episodes} episodes, {frames} frames, workers={workers}: wall {wall:.1f} s, "
          f"CPU {cpu:.1f} s, {frames / wall:.0f} frames/s wall")


def stage_timing() -> None:
    cfg = SynthConfig(episodes=1, frames=(300, 300))
    plan = plan_corpus(cfg)[0]
    t = {}
    with tempfile.TemporaryDirectory() as tmp:
        s = time.perf_counter()
        content = simulate_episode(plan, cfg)
        t["simulate (events, tactile, motion, detections)"] = time.perf_counter() - s
        s = time.perf_counter()
        write_episode(content, Path(tmp), SynthConfig(episodes=1, frames=(300, 300), video=False))
        t["json + npz files"] = time.perf_counter() - s
        s = time.perf_counter()
        renderer = content.renderer()
        frames = [renderer.frame(i) for i in range(plan.num_frames)]
        t["draw 300 chest frames"] = time.perf_counter() - s
        s = time.perf_counter()
        w = open_writer(Path(tmp) / "x.mp4", (keys.CAMERA_H, keys.CAMERA_W), keys.FPS, cfg.codec)
        for f in frames:
            w.write(f)  # the renderer draws BGR, what the writer takes
        w.release()
        t["encode 300 chest frames (mp4v)"] = time.perf_counter() - s
    for k, v in t.items():
        print(f"  {k}: {v * 1000:.0f} ms")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args()
    for w in args.workers:
        corpus_timing(args.episodes, w)
    print("one 300-frame episode, by stage:")
    stage_timing()


if __name__ == "__main__":
    main()

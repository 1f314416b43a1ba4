"""``make demo``: the whole online path on the bundled model, from nothing.

1. synthesise a short EgoTouch-format episode (``dtwm_data.synth``);
2. convert it to a rosbag2 bag (``dtwm_bags.convert``, mcap);
3. start the predictor node with the bundled checkpoint and a recorder of its outputs in this
   process, and play the bag with the replay executable (its own process) on the current
   ``ROS_DOMAIN_ID``;
4. write under ``--out``: per prediction the 36 frames as mp4 and a contact sheet (observed |
   predicted | ground truth, pressure grids beside the frames), and ``summary.json`` (latency per
   prediction, release probabilities, windows dropped).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m dtwm_ros.demo", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=Path("demo_out"), help="output folder (replaced)")
    p.add_argument("--frames", type=int, default=150, help="frames of the synthetic episode")
    p.add_argument("--seed", type=int, default=11, help="synthetic episode seed")
    p.add_argument("--checkpoint", default="", help="checkpoint folder (default: bundled)")
    p.add_argument("--steps", type=int, default=None,
                   help="denoising steps per prediction (default: the checkpoint's sampler config)")
    p.add_argument("--prediction-period", type=float, default=1.0,
                   help="seconds of stamp time between predictions")
    p.add_argument("--timeout", type=float, default=240.0, help="give up after this many seconds")
    return p.parse_args(argv)


def _make_bag(work: Path, frames: int, seed: int) -> tuple[Path, Path]:
    from dtwm_bags.convert import convert_episode
    from dtwm_data.synth import SynthConfig, synthesize_corpus

    (episode,) = synthesize_corpus(work / "corpus", config=SynthConfig(
        episodes=1, seed=seed, frames=(frames, frames)))
    bag = work / "episode_bag"
    summary = convert_episode(episode, bag)
    print(f"[demo] episode {episode.relative_to(work)} -> bag {bag} "
          f"({summary.frames} frames, {summary.duration_s:.1f} s)", flush=True)
    return episode, bag


def _run_graph(bag: Path, args: argparse.Namespace):
    import rclpy
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.parameter import Parameter

    from dtwm_ros.prediction_recorder import PredictionRecorder
    from dtwm_ros.predictor_node import PredictorNode
    from dtwm_ros.spin import BackgroundSpin

    rclpy.init()
    params = [Parameter("prediction_period", value=args.prediction_period),
              Parameter("checkpoint", value=args.checkpoint)]
    if args.steps is not None:
        params.append(Parameter("num_inference_steps", value=args.steps))
    node = PredictorNode(parameter_overrides=params)
    recorder = PredictionRecorder()
    executor = MultiThreadedExecutor(num_threads=3)
    for n in (node, recorder):
        executor.add_node(n)
    spinner = BackgroundSpin(executor)
    deadline = time.monotonic() + args.timeout
    try:
        while node.loop.bundle is None and node.loop.load_error is None:
            if time.monotonic() > deadline:
                raise TimeoutError("model did not load in time")
            time.sleep(0.1)
        if node.loop.load_error:
            raise RuntimeError(node.loop.load_error)
        # The player runs as its own process, as `ros2 run dtwm_ros replay` would: in this
        # process it would compete with the predictor for the interpreter lock.
        replay = subprocess.run([sys.executable, "-m", "dtwm_ros.replay_node", str(bag),
                                 "--wait-for-subscribers", "10", "--delay", "0.5"],
                                capture_output=True, text=True,
                                timeout=max(10.0, deadline - time.monotonic()))
        if replay.returncode != 0:
            raise RuntimeError(f"replay failed:\n{replay.stdout}{replay.stderr}")
        # Let the last submitted window finish (the worker drops stale ones as it goes).
        while node.loop.busy and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(0.5)  # last frames in flight to the recorder
        stats = {"windows_dropped": node.loop.windows_dropped,
                 "predictions_made": node.loop.predictions,
                 "window_counters": node.window.counters(),
                 "replay_log": replay.stderr.strip().splitlines()[-1:]}
        return recorder.complete(), stats
    finally:
        spinner.stop()
        for n in (node, recorder):
            n.destroy_node()
        rclpy.try_shutdown()


def _write_outputs(out: Path, episode: Path, done: list, stats: dict) -> dict:
    from dtwm_data import keys
    from dtwm_data.channels import onhand_mask
    from dtwm_data.contact_sheet import contact_sheet, write_png
    from dtwm_data.episode import read_episode
    from dtwm_data.video_io import resize_frames, write_video
    from dtwm_msg_adapters import contract as C

    ep = read_episode(episode)
    ts_ns = np.round(ep.ts * 1e9).astype(np.int64)
    all_frames = ep.read_frames(0, ep.num_frames)
    onhand = onhand_mask()
    rows = []
    for i, rec in enumerate(done):
        k = int(np.argmin(np.abs(ts_ns - rec.t_k_ns)))  # observed frame K of this prediction
        pred = np.stack(rec.ordered_frames())  # (36, H, W, 3)
        h, w = pred.shape[1:3]
        lo = k - keys.OBSERVED_K
        clip = resize_frames(all_frames[max(lo, 0):k + 1 + keys.PREDICT_FRAMES], (h, w))
        name = f"prediction_{i:02d}"
        write_video(out / f"{name}.mp4", pred)
        if lo >= 0 and len(clip) == keys.CLIP_FRAMES:
            pressure = ep.pressure[lo:lo + keys.CLIP_FRAMES]
            sheet = contact_sheet(clip[:keys.OBSERVE_FRAMES], pred, clip[keys.OBSERVE_FRAMES:],
                                  pressure, onhand, keys.OBSERVED_K)
            write_png(out / f"{name}_contact_sheet.png", sheet)
        diag = rec.diagnostics
        rows.append({
            "t_K": rec.t_k_ns / 1e9, "observed_frame": k,
            "latency_ms": diag[C.DIAG_TASK_PREDICTOR].number(C.DIAG_KEY_LATENCY),
            "hands": {hand: {key: diag[C.DIAG_TASK_HAND[hand]].values[key]
                             for key in C.DIAG_HAND_KEYS} for hand in keys.HANDS},
            "video": f"{name}.mp4",
        })
    summary = {"predictions": rows, **stats,
               "latency_ms_mean": float(np.mean([r["latency_ms"] for r in rows])) if rows else None}
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    return summary


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    start = time.perf_counter()
    out = args.out
    if out.exists():
        shutil.rmtree(out)
    work = out / "work"
    work.mkdir(parents=True)
    episode, bag = _make_bag(work, args.frames, args.seed)
    done, stats = _run_graph(bag, args)
    if not done:
        print("[demo] no complete prediction was recorded", file=sys.stderr)
        return 1
    summary = _write_outputs(out, episode, done, stats)
    print(f"[demo] {len(done)} predictions, mean latency {summary['latency_ms_mean']:.0f} ms, "
          f"windows dropped {stats['windows_dropped']}, {time.perf_counter() - start:.0f} s total")
    print(f"[demo] wrote {out}/summary.json, {out}/prediction_*.mp4 and "
          f"{out}/prediction_*_contact_sheet.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The running predictor node against "hold frame K", scored on what it published.

    python benchmarks/online_vs_trivial.py                        # bundled default, 3 unseen episodes
    python benchmarks/online_vs_trivial.py --episodes 6 --frames 400 --seed 8 \\
        --out docs/results/default_model/online_144x192/seed8
    python benchmarks/online_vs_trivial.py --seed 8 --param world_model:=motion --json motion.json

The online counterpart of ``default_vs_trivial.py``, through topics only (the demo's
machinery, nothing of the node imported):

1. a fresh synthetic corpus (seed 1: episodes the default never saw) -> one rosbag2 per
   episode (``dtwm_bags.convert``);
2. the predictor executable in its own process (``python -m dtwm_ros.predictor_node``, its
   sampler defaults from the checkpoint), a ``PredictionRecorder`` here, and each bag played by
   the replay executable in a third process, one after another;
3. every complete prediction (36 frames on ``dtwm/predicted_frames`` matched through the
   planner message) is scored against the frames that actually followed frame K in the episode
   (K = the camera frame whose stamp is the prediction's t_K).

The held frame is taken at the resolution the node publishes (``--frames-size``: frame K
resized to the published frames' size, what an untrained anchored node publishes; at
``camera`` frame K as the camera gave it), and both are resized bilinearly to the
clip resolution 320 x 432, where the ground truth and the
hand centroids (skeleton render, as the clip cache computes them) live. Metrics, intervals and
files are those of ``default_vs_trivial.py``. Predictions of one episode are 1.2 s apart by
default, so their 36-frame futures do not overlap; the intervals still treat predictions as
independent, which predictions of one episode are not quite.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from default_vs_trivial import GATES, comparison, score, summarise, write_results  # noqa: E402

from dtwm_data import keys  # noqa: E402


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--checkpoint", default="", help="checkpoint folder (default: bundled)")
    p.add_argument("--episodes", type=int, default=3, help="held-out synthetic episodes (one bag each)")
    p.add_argument("--frames-size", default="",
                   help="node parameter frames_size: model (the model resolution), camera (the "
                        "camera's) or HxW; default: the node's (model)")
    p.add_argument("--frames", type=int, default=400, help="frames per episode")
    p.add_argument("--seed", type=int, default=1, help="corpus seed (the default trains on 0)")
    p.add_argument("--prediction-period", type=float, default=1.2, help="node parameter prediction_period (s)")
    p.add_argument("--timeout", type=float, default=900.0, help="give up after this many seconds")
    p.add_argument("--settle", type=float, default=20.0,
                   help="after a bag, wait until no predicted frame arrived for this long (s)")
    p.add_argument("--work", type=Path, default=None, help="corpus / bag folder (default: temporary)")
    p.add_argument("--param", action="append", default=[], metavar="NAME:=VALUE",
                   help="another node parameter, e.g. world_model:=motion or tactile_scale:=0.0 (repeatable)")
    p.add_argument("--out", type=Path, default=None, help="write per_clip.csv and summary.json here")
    p.add_argument("--json", type=Path, default=None,
                   help="write per-prediction scores here (for paired_scores.py --k-tolerance)")
    args = p.parse_args(argv)
    for item in args.param:
        if ":=" not in item:
            p.error(f"--param {item!r}: expected NAME:=VALUE")
    return args


# ------------------------------------------------------------------------------ the graph
def make_bags(work: Path, episodes: int, frames: int, seed: int) -> list[tuple[Path, Path]]:
    from dtwm_bags.convert import convert_episode
    from dtwm_data.synth import SynthConfig, synthesize_corpus

    eps = synthesize_corpus(work / "corpus", config=SynthConfig(episodes=episodes, seed=seed,
                                                                 frames=(frames, frames)), overwrite=True)
    out = []
    for i, ep in enumerate(eps):
        bag = work / f"bag_{i:02d}"
        shutil.rmtree(bag, ignore_errors=True)  # ours, from an earlier run with the same --work
        convert_episode(ep, bag)
        out.append((ep, bag))
    return out


def start_predictor(checkpoint: str, period: float, log: Path, extra: list[str] = ()) -> subprocess.Popen:
    """The predictor executable; ``extra``: more ``--ros-args`` (e.g. ``["-p", "seed:=1"]``)."""
    cmd = [sys.executable, "-m", "dtwm_ros.predictor_node", "--ros-args", "-p", f"prediction_period:={period}",
           *extra]
    if checkpoint:  # rcl refuses an empty override; unset means the bundled default
        cmd += ["-p", f"checkpoint:={checkpoint}"]
    return subprocess.Popen(cmd, stdout=log.open("w"), stderr=subprocess.STDOUT, text=True)


def stop_process(node: subprocess.Popen | None, timeout: float) -> None:
    """Ctrl-C a node process (its clean shutdown path); kill it if it has not exited in ``timeout`` s."""
    if node is None or node.poll() is not None:
        return
    node.send_signal(signal.SIGINT)
    try:
        node.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        node.kill()
        node.wait(10)


def _alive(node: subprocess.Popen, log: Path) -> None:
    if node.poll() is not None:
        raise RuntimeError(f"the predictor exited ({node.returncode}):\n{log.read_text()[-3000:]}")


def wait_until_loaded(recorder, node, log: Path, deadline: float) -> None:
    """Wait (bounded by ``deadline``) until the node's 1 Hz status says its model is up: the
    ``state`` of its predictor status is past unconfigured / loading (raise if it failed)."""
    from dtwm_msg_adapters import contract as C

    while True:
        _alive(node, log)
        if time.monotonic() > deadline:
            raise TimeoutError("the predictor's model did not load in time")
        with recorder.lock:
            latest = recorder.status_only[-1] if recorder.status_only else {}
        status = latest.get(C.DIAG_TASK_PREDICTOR)
        state = status.values.get(C.DIAG_KEY_STATE) if status is not None else None
        if state == C.STATE_FAILED:
            raise RuntimeError(f"the predictor failed to load: {status.message}")
        if state is not None and state not in (C.STATE_UNCONFIGURED, C.STATE_LOADING):
            return
        time.sleep(0.2)


def play(bag: Path, recorder, deadline: float, settle_s: float, rate: float = 1.0) -> list:
    """Replay one bag (at ``rate`` times real time); return the complete predictions it
    produced once ``settle_s`` passed without a new predicted frame (the recorder is then
    emptied: episodes share stamps)."""
    replay = subprocess.run([sys.executable, "-m", "dtwm_ros.replay_node", str(bag),
                             "--wait-for-subscribers", "10", "--delay", "0.5", "--rate", str(rate)],
                            capture_output=True, text=True, timeout=max(10.0, deadline - time.monotonic()))
    if replay.returncode != 0:
        raise RuntimeError(f"replay of {bag} failed:\n{replay.stdout}{replay.stderr}")
    print(f"{bag.name}: " + " ".join(replay.stderr.strip().splitlines()[-1:]), flush=True)
    count, last = -1, time.monotonic()
    while time.monotonic() - last < settle_s and time.monotonic() < deadline:
        with recorder.lock:
            n = len(recorder.frame_stamps)
        if n != count:
            count, last = n, time.monotonic()
        time.sleep(0.2)
    done = recorder.complete()
    with recorder.lock:
        recorder.predictions.clear()
        recorder._pending_frames.clear()  # the recorder has no reset; its state is plain dicts
        recorder.frame_stamps.clear()
    return done


# ------------------------------------------------------------------------------- scoring
class EpisodeTruth:
    """Frames, stamps and skeleton-render hand centroids of one episode at the clip resolution."""

    def __init__(self, episode: Path):
        from dtwm_data.clips import ClipConfig
        from dtwm_data.episode import read_episode
        from dtwm_data.joints import fill_gaps

        self.ep = read_episode(episode)
        self.ts_ns = np.round(self.ep.ts * 1e9).astype(np.int64)
        self.frames = self.ep.read_frames(0, self.ep.num_frames)
        self.hw = (keys.CACHE_H, keys.CACHE_W)
        self.joints, self.valid = fill_gaps(self.ep.joints, self.ep.joints_valid, ClipConfig().max_gap)

    def at(self, t_k_ns: int):
        """(frame K, ground truth K+1..K+36 at 320 x 432, centroids, validity) or None near the end."""
        from dtwm_data.skeleton import skeleton_centroids

        k = int(np.argmin(np.abs(self.ts_ns - t_k_ns)))
        stop = k + 1 + keys.PREDICT_FRAMES
        if stop > len(self.frames):
            return None
        sl = slice(k, stop)
        cen, ok = skeleton_centroids(self.joints[sl], self.valid[sl], self.frames.shape[1:3], self.hw)
        big = [cv2.resize(f, self.hw[::-1], interpolation=cv2.INTER_AREA) for f in self.frames[sl]]
        return k, np.stack(big), cen, ok


def score_prediction(rec, truth: EpisodeTruth, name: str) -> dict | None:
    from dtwm_data.video_io import resize_frames
    from dtwm_model.network.inputs import frames_to_tensor, to_uint8

    got = truth.at(rec.t_k_ns)
    if got is None:
        return None
    k, clip, cen, ok = got
    pred = np.stack(rec.ordered_frames())  # (36, h, w, 3) at the published size
    model_hw = pred.shape[1:3]
    held = to_uint8(frames_to_tensor(truth.frames[k][None], model_hw))  # what the node sees
    pred_up = resize_frames(pred, truth.hw, "bilinear")
    held_up = np.repeat(resize_frames(held, truth.hw, "bilinear"), len(pred), axis=0)
    gt = clip[1:]
    args = (gt, cen[1:], ok[1:], cen[0], ok[0])
    return {"clip_id": f"{name}@{k}", "seconds": float("nan"), "published_hw": list(model_hw),
            "model": score(pred_up, *args), "trivial": score(held_up, *args)}


def main(argv=None) -> int:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from dtwm_ros.prediction_recorder import PredictionRecorder
    from dtwm_ros.spin import BackgroundSpin

    args = parse_args(argv)
    deadline = time.monotonic() + args.timeout
    rows, node = [], None
    with tempfile.TemporaryDirectory(prefix="dtwm_online_") as tmp:
        work = args.work or Path(tmp)
        bags = make_bags(work, args.episodes, args.frames, args.seed)
        rclpy.init()
        recorder = PredictionRecorder("dtwm_online_benchmark")
        executor = SingleThreadedExecutor()
        executor.add_node(recorder)
        spinner = BackgroundSpin(executor)
        try:
            log = work / "predictor.log"
            extra = (["-p", f"frames_size:={args.frames_size}"] if args.frames_size else []) + \
                [a for item in args.param for a in ("-p", item)]
            node = start_predictor(args.checkpoint, args.prediction_period, log, extra)
            wait_until_loaded(recorder, node, log, deadline)
            for i, (episode, bag) in enumerate(bags):
                done = play(bag, recorder, deadline, args.settle)
                _alive(node, log)
                truth = EpisodeTruth(episode)
                scored = [r for r in (score_prediction(p, truth, f"episode{i}") for p in done) if r]
                rows += scored
                print(f"{bag.name}: {len(done)} predictions recorded, {len(scored)} scored", flush=True)
        finally:
            stop_process(node, timeout=10)
            spinner.stop()
            recorder.destroy_node()
            rclpy.try_shutdown()
    if not rows:
        print("no prediction could be scored", file=sys.stderr)
        return 1
    table = comparison(rows)
    published = "x".join(str(n) for n in rows[0]["published_hw"])
    print(f"{len(rows)} online predictions (seed {args.seed}, ROS_DOMAIN_ID "
          f"{os.environ.get('ROS_DOMAIN_ID', '0')}); model and held frame at the published resolution "
          f"{published}, resized to {keys.CACHE_H}x{keys.CACHE_W}")
    print(summarise(table))
    gates = [m for m in GATES if not table[m]["model_better"]]
    print("all four margins exclude 0 in the model's favour" if not gates else f"NOT shown: {', '.join(gates)}")
    if args.out:
        write_results(args.out, rows, table, {"checkpoint": args.checkpoint or "bundled", "seed": args.seed,
                                              "episodes": args.episodes, "frames": args.frames,
                                              "predictions": len(rows), "online": True,
                                              "frames_size": args.frames_size or "node default",
                                              "params": args.param, "published_hw": rows[0]["published_hw"]})
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""CPU cost of scoring one prediction in the node's self-evaluation, against the composition it
replaced, on the same frames in one run.

    python benchmarks/self_eval_scoring.py                 # 12 windows of a fresh synthetic episode
    python benchmarks/self_eval_scoring.py --windows 4     # smoke

Each prediction is scored twice, the forecast and the held frame (``OnlineEvaluator.score``):
36 frames at 320x432 against the frames that came next. Every path runs in this process on one
thread (the worker's thread in the node), in turn per window:

* **shared**: ``dtwm_eval.online_scores.forecast_scores_many`` on both at once (what the node
  does since session 11: the ground truth's SSIM statistics, hand silhouettes and hand tracks
  computed once for the two);
* **per forecast**: ``forecast_scores`` on each (session 10's composition: the ground truth's
  side computed twice), with the same estimators (OpenCV-box-filter SSIM, ``hand_iou`` alone,
  one hand tracking per video);
* **reference**: the composition before those, the evaluation library's per-clip functions,
  called per hand (scikit-image SSIM on the float64 channel mean, ``hand_behaviour`` with its
  flow and DTW, ``track_scores`` once per hand); ``tests/online_reference.py`` composes it too.

It prints the median milliseconds per prediction of each, with the interquartile range, and the
largest difference between their scores (they must agree).

``--interpreter-lock`` instead measures what the node's process does to the shared path: each
window is scored alone and beside a Python thread that spins (as the executor's callbacks hold
the interpreter lock), at the node's 0.2 ms switch interval and at Python's default 5 ms, in
turn, and the scoring thread's own CPU time (``time.thread_time``) is printed for each.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from dtwm_data import keys  # noqa: E402


def library_hand_scores(pred, gt, cen, ok, start, start_ok) -> dict[str, float]:
    """Each hand's IoU and position error from the evaluation library's per-clip functions,
    called once per hand with the other hand masked out. ``cen`` / ``ok``: (T, 2, 2) / (T, 2)
    centroids and validity of frames K+1..; ``start`` / ``start_ok``: those of frame K. The
    offline reference of the online tests (``tests/online_reference.py``) composes it too."""
    from dtwm_eval.config import HandMetricConfig, TrackMetricConfig
    from dtwm_eval.hand_metrics import hand_behaviour
    from dtwm_eval.hand_tracks import track_scores

    out = {}
    for h, hand in enumerate(keys.HANDS):
        only, only_k = np.zeros_like(ok), np.zeros_like(start_ok)
        only[:, h], only_k[h] = ok[:, h], start_ok[h]
        out[f"{hand}/hand_iou"] = hand_behaviour(pred, gt, cen, only, HandMetricConfig())["hand_iou"]
        out[f"{hand}/hand_track_px"] = track_scores(pred, gt, start, only_k, TrackMetricConfig())["hand_track_px"]
    return out


def reference_scores(pred, gt, cen, ok, start, start_ok) -> dict[str, float]:
    """The pre-change composition (see the module docstring)."""
    from skimage.metrics import structural_similarity

    from dtwm_data.pixel_metrics import psnr_frames

    psnr = psnr_frames(pred, gt)
    grey_p, grey_g = pred.astype(np.float64).mean(-1), gt.astype(np.float64).mean(-1)
    out = {"psnr": float(psnr[np.isfinite(psnr)].mean()),
           "ssim": float(np.mean([structural_similarity(g, p, data_range=255) for g, p in zip(grey_g, grey_p)]))}
    return {**out, **library_hand_scores(pred, gt, cen, ok, start, start_ok)}


def windows(n: int, seed: int):
    """(forecast, held, ground truth, centroids, validity, centroids at K, validity at K) of
    ``n`` windows of one synthetic episode at the scoring resolution."""
    from dtwm_data.episode import read_episode
    from dtwm_data.skeleton import skeleton_centroids
    from dtwm_data.synth import SynthConfig, synthesize_corpus
    from dtwm_eval.metrics import gaussian_blur_frames

    hw, horizon = (keys.CACHE_H, keys.CACHE_W), keys.PREDICT_FRAMES
    with tempfile.TemporaryDirectory(prefix="dtwm_score_") as tmp:
        frames_needed = 13 + n * 15 + horizon + 1
        ep = read_episode(synthesize_corpus(Path(tmp), config=SynthConfig(
            episodes=1, seed=seed, frames=(frames_needed, frames_needed)), overwrite=True)[0])
        camera = ep.read_frames(0, ep.num_frames)
        video = np.stack([cv2.resize(f, hw[::-1], interpolation=cv2.INTER_AREA) for f in camera])
        joints, valid = np.asarray(ep.joints), np.asarray(ep.joints_valid)
    for i in range(n):
        k = 12 + 15 * i
        sl = slice(k, k + 1 + horizon)
        cen, ok = skeleton_centroids(joints[sl], valid[sl], camera.shape[1:3], hw)
        gt = video[k + 1:k + 1 + horizon]
        forecast = gaussian_blur_frames(np.roll(gt, 1, axis=0), 2.0)  # a stand-in for a model
        yield forecast, np.repeat(video[k:k + 1], horizon, axis=0), gt, cen[1:], ok[1:], cen[0], ok[0]


class _Spinner:
    """A Python thread that only wants the interpreter lock, while open."""

    def __enter__(self):
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()
        return self

    def _spin(self) -> None:
        n = 0
        while not self._stop.is_set():
            n += 1

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()


def interpreter_lock(n: int, seed: int) -> int:
    """``--interpreter-lock`` (see the module docstring)."""
    from dtwm_eval.online_scores import forecast_scores_many

    cases = [(f"{'with' if busy else 'no'} spinning thread, switch {ms} ms", busy, ms / 1e3)
             for ms in (0.2, 5.0) for busy in (False, True)]
    cpu = {name: [] for name, _, _ in cases}
    default = sys.getswitchinterval()
    try:
        for i, (forecast, held, gt, cen, ok, start, start_ok) in enumerate(windows(n, seed)):
            for name, busy, interval in cases[i % len(cases):] + cases[:i % len(cases)]:
                sys.setswitchinterval(interval)
                with _Spinner() if busy else contextlib.nullcontext():
                    t = time.thread_time()
                    forecast_scores_many([forecast, held], gt, cen, ok, start, start_ok)
                    cpu[name].append(time.thread_time() - t)
    finally:
        sys.setswitchinterval(default)
    print(f"the scoring thread's CPU per prediction (shared path, 1 thread), {n} windows:")
    for name, ts in cpu.items():
        q1, med, q3 = np.percentile(np.asarray(ts) * 1000, [25, 50, 75])
        print(f"  {name:38s} median {med:6.0f} ms  (IQR {q1:.0f}-{q3:.0f})")
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--windows", type=int, default=12, help="predictions scored (default 12)")
    p.add_argument("--seed", type=int, default=1, help="synthetic episode seed (default 1)")
    p.add_argument("--interpreter-lock", action="store_true",
                   help="the scoring thread's CPU alone and beside a spinning Python thread")
    a = p.parse_args(argv)
    cv2.setNumThreads(1)
    if a.interpreter_lock:
        return interpreter_lock(a.windows, a.seed)
    from dtwm_eval.online_scores import forecast_scores, forecast_scores_many

    paths = {
        "shared": lambda fc, held, *gt: forecast_scores_many([fc, held], *gt),
        "per forecast": lambda fc, held, *gt: [forecast_scores(x, *gt) for x in (fc, held)],
        "reference": lambda fc, held, *gt: [reference_scores(x, *gt) for x in (fc, held)],
    }
    times = {name: [] for name in paths}
    worst = 0.0
    for i, (forecast, held, gt, cen, ok, start, start_ok) in enumerate(windows(a.windows, a.seed)):
        names = list(paths)
        got = {}
        for name in names[i % len(names):] + names[:i % len(names)]:  # each path goes first in turn
            t = time.perf_counter()
            got[name] = paths[name](forecast, held, gt, cen, ok, start, start_ok)
            times[name].append(time.perf_counter() - t)
        for name in ("shared", "per forecast"):
            for cur, ref in zip(got[name], got["reference"]):
                for key, v in ref.items():
                    if np.isfinite(v) or np.isfinite(cur[key]):
                        worst = max(worst, abs(cur[key] - v))
    print(f"scoring one prediction (forecast + held frame, 36 frames at {keys.CACHE_H}x{keys.CACHE_W}, "
          f"1 thread), {a.windows} windows:")
    for name, ts in times.items():
        q1, med, q3 = np.percentile(np.asarray(ts) * 1000, [25, 50, 75])
        print(f"  {name:12s} median {med:7.0f} ms  (IQR {q1:.0f}-{q3:.0f})")
    # the paths ran on the same windows, so the ratio is paired per window
    ratio = np.asarray(times["per forecast"]) / np.asarray(times["shared"])
    boot = np.random.default_rng(0).choice(ratio, (2000, len(ratio))).mean(axis=1)
    lo, hi = np.percentile(boot, [2.5, 97.5])
    med = {name: float(np.median(ts)) for name, ts in times.items()}
    print(f"  per forecast / shared, per window: mean {ratio.mean():.2f}x [95% bootstrap {lo:.2f}, {hi:.2f}]; "
          f"reference / shared: {med['reference'] / med['shared']:.1f}x; largest score difference {worst:.2e}")
    return 0 if worst < 1e-9 else 1


if __name__ == "__main__":
    sys.exit(main())

"""Scoring throughput: clips per second of ``ClipScorer`` on synthetic 320x432 clips.

    python benchmarks/scoring.py [--clips 4] [--threads 2] [--sanity] [--device cpu]

Each clip is the paper's scored window (36 predicted frames, generated at 384x512 and resized
to 320x432) with every metric of the protocol. LPIPS uses the real AlexNet weights when they
are in torchvision's cache (or --alexnet-weights); otherwise a random trunk, which costs the
same compute, and the output says so. Prints one line per configuration.
"""

from __future__ import annotations

import argparse
import os
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clips", type=int, default=4)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--alexnet-weights", default=None)
    ap.add_argument("--sanity", action="store_true", help="also time the blur check and photometric probe")
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", str(args.threads))

    import cv2
    import torch

    from dtwm_data.video_io import resize_frames
    from dtwm_eval.config import ScoreConfig
    from dtwm_eval.io import PredictedClip
    from dtwm_eval.lpips_metric import LPIPSMetric, LPIPSWeightsMissing
    from dtwm_eval.scoring import ClipScorer
    from dtwm_eval.synthetic import synthetic_pair

    torch.set_num_threads(args.threads)
    cv2.setNumThreads(args.threads)
    try:
        metric = LPIPSMetric(args.alexnet_weights, device=args.device)
        backbone = "ImageNet AlexNet"
    except LPIPSWeightsMissing:
        metric = LPIPSMetric(random_backbone=True, device=args.device)
        backbone = "RANDOM AlexNet trunk (real weights absent; same compute)"
    pairs = []
    for seed in range(args.clips):
        gt, pred = synthetic_pair(seed)
        pairs.append((gt, PredictedClip(gt.clip_id, resize_frames(pred[13:], (384, 512), "bilinear"), 13)))
    configs = {"protocol": ScoreConfig()}
    if args.sanity:
        configs["protocol + blur 1,2,3 + probe"] = ScoreConfig(blur_sigmas=(1, 2, 3), photometric_probe=True)
    for name, cfg in configs.items():
        scorer = ClipScorer(cfg, metric)
        scorer.score(pairs[0][1], pairs[0][0])  # warm-up (allocations, OpenCV init)
        start = time.perf_counter()
        for gt, pred in pairs:
            scorer.score(pred, gt)
        dt = time.perf_counter() - start
        print(f"{name}: {args.clips / dt:.3f} clips/s ({dt / args.clips:.2f} s/clip) on {args.threads} "
              f"thread(s), device {args.device}, LPIPS {backbone}")


if __name__ == "__main__":
    main()

"""The bundled default model against the trivial forecast "repeat the last observed frame".

    python benchmarks/default_vs_trivial.py                       # bundled default, 6 unseen episodes
    python benchmarks/default_vs_trivial.py --checkpoint runs/tiny --episodes 10 --json out.json

A fresh synthetic corpus (seed 1 by default; the default model trains on seed 0) gives held-out
clips. Each is split at K = 12; the model predicts frames 13..48 at its resolution, resized
bilinearly to the stored 320 x 432 as the evaluation protocol does; the trivial forecast repeats
frame 12. Both are scored on the 36 predicted frames with ``dtwm_eval``'s estimators:

* hand-position error: distance (px at 320 x 432) between the centroids of the dark glove
  silhouette in prediction and ground truth, inside a crop centred on the ground-truth hand
  (``hand_behaviour``'s ``hand_centroid_px``), with IoU, the silhouette area ratio (ideal 1) and
  the share of (frame, hand) crops where the prediction has any silhouette at all. Read them
  together: dark noise spread over a crop has its centroid at the crop centre, i.e. at the
  ground-truth hand, so a low ``hand_px`` with an area ratio far from 1 is not a good forecast.
  ``hand_px_kcrop`` is the same distance in crops centred on the hand's position at frame K
  (known before the prediction), which that noise cannot game;
* MSE, PSNR and SSIM over full frames (``psnr_frames``, ``ssim_frames``).

Prints per-metric means over clips for both and the paired model - trivial difference.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from dtwm_data import keys


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--checkpoint", type=Path, default=None, help="checkpoint (default: bundled)")
    p.add_argument("--episodes", type=int, default=6, help="held-out synthetic episodes")
    p.add_argument("--seed", type=int, default=1, help="corpus seed (the default trains on 0)")
    p.add_argument("--max-clips", type=int, default=24, help="score at most this many clips")
    p.add_argument("--steps", type=int, default=None, help="denoising steps (default: the checkpoint's)")
    p.add_argument("--guidance", type=float, default=None, help="guidance scale (default: the checkpoint's)")
    p.add_argument("--work", type=Path, default=None, help="corpus / clip folder (default: temporary)")
    p.add_argument("--json", type=Path, default=None, help="write per-clip scores here")
    return p.parse_args(argv)


def held_out_clips(work: Path, episodes: int, seed: int):
    from dtwm_data.clips import ClipStore, build_clip_cache
    from dtwm_data.synth import synthesize_corpus

    if not (work / "clips" / keys.CLIP_MANIFEST).is_file():
        synthesize_corpus(work / "corpus", episodes=episodes, seed=seed, overwrite=True)
        build_clip_cache(work / "corpus", work / "clips", progress=False, overwrite=True)
    return ClipStore(work / "clips")


def silhouette_share(pred, centroids, valid, cfg) -> float:
    """Share of ground-truth hand crops in which the prediction has any dark pixel."""
    from dtwm_eval.hand_metrics import hand_boxes, silhouette

    boxes = hand_boxes(centroids, valid, pred.shape[1:3], cfg.crop_size)
    hits = [silhouette(pred[t, b[0]:b[1], b[2]:b[3]], cfg.dark_threshold).any()
            for t, row in enumerate(boxes) for b in row if b is not None]
    return float(np.mean(hits)) if hits else float("nan")


def hand_px_observed_crop(pred, gt, centroids, valid, last, last_valid, size: int = 160) -> float:
    """Silhouette-centroid distance in crops centred on each hand's location at frame K (known
    before the prediction), not on the ground truth: noise then centres on the last observed
    position -- where the trivial forecast's hand is -- so only real motion lowers it."""
    from dtwm_eval.config import HandMetricConfig
    from dtwm_eval.hand_metrics import centred_box, mask_centroid, silhouette

    thr, (h, w) = HandMetricConfig().dark_threshold, gt.shape[1:3]
    dist = []
    for hand in range(2):
        if not last_valid[hand]:
            continue
        box = centred_box((last[hand, 0] * h - 0.5, last[hand, 1] * w - 0.5), size, (h, w))
        y0, y1, x0, x1 = box
        for t in range(len(gt)):
            if not valid[t, hand]:
                continue
            cp = mask_centroid(silhouette(pred[t, y0:y1, x0:x1], thr), box)
            cg = mask_centroid(silhouette(gt[t, y0:y1, x0:x1], thr), box)
            if cp is not None and cg is not None:
                dist.append(float(np.linalg.norm(cp - cg)))
    return float(np.mean(dist)) if dist else float("nan")


def score(pred: np.ndarray, gt: np.ndarray, centroids, valid, last, last_valid) -> dict[str, float]:
    from dtwm_eval.config import HandMetricConfig
    from dtwm_eval.hand_metrics import hand_behaviour
    from dtwm_eval.metrics import psnr_frames, ssim_frames

    cfg = HandMetricConfig()
    hand = hand_behaviour(pred, gt, centroids, valid, cfg)
    mse = float(np.mean((pred.astype(np.float64) - gt.astype(np.float64)) ** 2))
    psnr = psnr_frames(pred, gt)
    return {"hand_px": hand["hand_centroid_px"], "hand_iou": hand["hand_iou"],
            "hand_area_ratio": hand["hand_area_ratio"],
            "hand_px_kcrop": hand_px_observed_crop(pred, gt, centroids, valid, last, last_valid),
            "silhouette_share": silhouette_share(pred, centroids, valid, cfg), "mse": mse,
            "psnr": float(np.mean(psnr[np.isfinite(psnr)])), "ssim": float(np.mean(ssim_frames(pred, gt)))}


def evaluate(predictor, store, max_clips: int) -> list[dict]:
    from dtwm_eval.metrics import resize_frames

    from dtwm_model.predictor import window_from_clip

    rows = []
    k = keys.OBSERVED_K
    for clip_id in store.clip_ids[:max_clips]:
        s = store.load(clip_id)
        gt = np.asarray(s.video[k + 1:])
        hw = gt.shape[1:3]
        t0 = time.perf_counter()
        pred = resize_frames(predictor.predict(window_from_clip(s, k), k).frames, hw)
        seconds = time.perf_counter() - t0
        trivial = np.repeat(np.asarray(s.video[k:k + 1]), len(gt), axis=0)
        cen, ok = s.centroids[k + 1:], s.centroid_valid[k + 1:]
        last, last_ok = s.centroids[k], s.centroid_valid[k]
        rows.append({"clip_id": clip_id, "seconds": seconds, "model": score(pred, gt, cen, ok, last, last_ok),
                     "trivial": score(trivial, gt, cen, ok, last, last_ok)})
        print(f"{clip_id}: hand {rows[-1]['model']['hand_px']:.1f} px vs trivial "
              f"{rows[-1]['trivial']['hand_px']:.1f} px ({seconds:.1f} s)", flush=True)
    return rows


def summarise(rows: list[dict]) -> str:
    lines = [f"{'metric':<18}{'model':>10}{'trivial':>10}{'model-trivial':>15}  better",
             "-" * 62]
    lower = {"hand_px", "hand_px_kcrop", "mse"}
    for m in ("hand_px", "hand_px_kcrop", "hand_iou", "hand_area_ratio", "silhouette_share", "mse", "psnr",
              "ssim"):
        a = np.array([r["model"][m] for r in rows], dtype=float)
        b = np.array([r["trivial"][m] for r in rows], dtype=float)
        ok = np.isfinite(a) & np.isfinite(b)
        d = float(np.mean(a[ok] - b[ok])) if ok.any() else float("nan")
        if m == "hand_area_ratio":  # ideal 1
            better = "model" if abs(np.nanmean(a) - 1) < abs(np.nanmean(b) - 1) else "trivial"
        else:
            better = "model" if (d < 0) == (m in lower) else "trivial"
        lines.append(f"{m:<18}{np.nanmean(a):>10.3f}{np.nanmean(b):>10.3f}{d:>15.3f}  {better}"
                     f"  (n={int(ok.sum())})")
    return "\n".join(lines)


def main(argv=None) -> int:
    from dtwm_model.predictor import Predictor

    args = parse_args(argv)
    overrides = {k: v for k, v in {"num_inference_steps": args.steps, "guidance_scale": args.guidance}.items()
                 if v is not None}
    predictor = Predictor.from_checkpoint(args.checkpoint, **overrides)
    with tempfile.TemporaryDirectory(prefix="dtwm_heldout_") as tmp:
        store = held_out_clips(args.work or Path(tmp), args.episodes, args.seed)
        print(f"{len(store)} held-out clips (synthetic seed {args.seed}); scoring "
              f"{min(len(store), args.max_clips)} with {predictor.cfg.sampler.num_inference_steps} steps")
        rows = evaluate(predictor, store, args.max_clips)
    print(summarise(rows))
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The bundled default model against the trivial forecast "repeat the last observed frame".

    python benchmarks/default_vs_trivial.py                       # bundled default, 6 unseen episodes
    python benchmarks/default_vs_trivial.py --checkpoint runs/tiny --episodes 10 --json out.json
    python benchmarks/default_vs_trivial.py --world-model motion --json motion.json   # then paired_scores.py

A fresh synthetic corpus (seed 1 by default; the default model trains on seed 0, and its
training-time check uses seed 1000) gives held-out clips from unseen episodes. Each is split at
K = 12; the model predicts frames 13..48 at the stored 320 x 432: an anchored model (the tiny
preset) adds its predicted change, upsampled, to frame 12 at that size; other models' frames are
resized bilinearly as the evaluation protocol does. The trivial forecast repeats frame 12. Both
are scored on the 36 predicted frames with ``dtwm_eval``'s estimators:

* hand-position error: distance (px at 320 x 432) between the centroids of the dark glove
  silhouette in prediction and ground truth, inside a crop centred on the ground-truth hand
  (``hand_behaviour``'s ``hand_centroid_px``), with IoU, the silhouette area ratio (ideal 1) and
  the share of (frame, hand) crops where the prediction has any silhouette at all. Read them
  together: dark noise spread over a crop has its centroid at the crop centre, i.e. at the
  ground-truth hand, so a low ``hand_px`` with an area ratio far from 1 is not a good forecast.
  ``hand_px_kcrop`` is the same distance in crops centred on the hand's position at frame K
  (known before the prediction), which that noise cannot game;
* MSE, PSNR and SSIM over full frames (``psnr_frames``, ``ssim_frames``).

Prints, for every metric, both means and the clip-paired margin model - held frame with its 95%
bootstrap interval (20,000 resamples, ``dtwm_eval.stats``), and whether the four margins the
issue asks for (PSNR, SSIM, IoU, hand_px_kcrop) exclude 0 in the model's favour. ``--out``
writes ``per_clip.csv``, ``summary.json`` and a contact sheet of the clip whose true hands move
most.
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


def add_held_out_args(p: argparse.ArgumentParser) -> None:
    """The held-out set every 'against the held frame' benchmark scores on."""
    p.add_argument("--checkpoint", type=Path, default=None, help="checkpoint (default: bundled)")
    p.add_argument("--episodes", type=int, default=6, help="held-out synthetic episodes")
    p.add_argument("--seed", type=int, default=1, help="corpus seed (the default trains on 0)")
    p.add_argument("--max-clips", type=int, default=24, help="score at most this many clips")


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_held_out_args(p)
    p.add_argument("--steps", type=int, default=None, help="denoising steps (default: the checkpoint's)")
    p.add_argument("--guidance", type=float, default=None, help="guidance scale (default: the checkpoint's)")
    p.add_argument("--world-model", choices=("full", "motion"), default=None,
                   help="which parts of the checkpoint predict (the node's world_model; default full)")
    p.add_argument("--tactile-scale", type=float, default=None,
                   help="0: no touch anywhere in the prediction (the hand head's vision-only twin); "
                        "default: the checkpoint's")
    p.add_argument("--work", type=Path, default=None, help="corpus / clip folder (default: temporary)")
    p.add_argument("--json", type=Path, default=None, help="write per-clip scores here (JSON)")
    p.add_argument("--out", type=Path, default=None,
                   help="write per_clip.csv, summary.json and contact_sheet.png here "
                        "(the committed ones: docs/results/default_model)")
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


def score(pred: np.ndarray, gt: np.ndarray, centroids, valid, last, last_valid) -> dict[str, float]:
    from dtwm_data.pixel_metrics import psnr_frames, ssim_frames
    from dtwm_eval.config import HandMetricConfig
    from dtwm_eval.hand_metrics import hand_behaviour
    from dtwm_eval.hand_tracks import observed_crop_centroid_px

    cfg = HandMetricConfig()
    hand = hand_behaviour(pred, gt, centroids, valid, cfg)
    mse = float(np.mean((pred.astype(np.float64) - gt.astype(np.float64)) ** 2))
    psnr = psnr_frames(pred, gt)
    return {"hand_px": hand["hand_centroid_px"], "hand_iou": hand["hand_iou"],
            "hand_area_ratio": hand["hand_area_ratio"],
            "hand_px_kcrop": observed_crop_centroid_px(pred, gt, centroids, valid, last, last_valid),
            "silhouette_share": silhouette_share(pred, centroids, valid, cfg), "mse": mse,
            "psnr": float(np.mean(psnr[np.isfinite(psnr)])), "ssim": float(np.mean(ssim_frames(pred, gt)))}


METRICS = ("hand_px_kcrop", "hand_iou", "psnr", "ssim", "hand_px", "hand_area_ratio", "silhouette_share", "mse")
LOWER = {"hand_px", "hand_px_kcrop", "mse"}
GATES = ("psnr", "ssim", "hand_iou", "hand_px_kcrop")  # the four margins


def predict_frames(predictor, sample, k: int, hw) -> np.ndarray:
    """The model's frames K+1.. at the clip's resolution ``hw``: an anchored model adds its
    predicted change to frame K at ``hw``; others are resized bilinearly (the protocol's)."""
    from dtwm_data.clip_window import window_from_clip
    from dtwm_data.video_io import resize_frames

    return resize_frames(predictor.predict(window_from_clip(sample, k), k, out_hw=hw).frames, hw, "bilinear")


def evaluate(predictor, store, max_clips: int, others: dict | None = None) -> list[dict]:
    """Per clip the model's and the held frame's scores; ``others`` (name -> a function
    (predictor, sample, k, hw) -> frames K+1..) adds more forecasts of the same clips, scored
    alike under their names."""
    rows = []
    k = keys.OBSERVED_K
    for clip_id in store.clip_ids[:max_clips]:
        s = store.load(clip_id)
        gt = np.asarray(s.video[k + 1:])
        t0 = time.perf_counter()
        pred = predict_frames(predictor, s, k, gt.shape[1:3])
        seconds = time.perf_counter() - t0
        trivial = np.repeat(np.asarray(s.video[k:k + 1]), len(gt), axis=0)
        args = (gt, s.centroids[k + 1:], s.centroid_valid[k + 1:], s.centroids[k], s.centroid_valid[k])
        rows.append({"clip_id": clip_id, "seconds": seconds, "model": score(pred, *args),
                     "trivial": score(trivial, *args),
                     **{name: score(frames(predictor, s, k, gt.shape[1:3]), *args)
                        for name, frames in (others or {}).items()}})
        print(f"{clip_id}: PSNR {rows[-1]['model']['psnr']:.2f} vs held {rows[-1]['trivial']['psnr']:.2f} dB, "
              f"hand_px_kcrop {rows[-1]['model']['hand_px_kcrop']:.1f} vs {rows[-1]['trivial']['hand_px_kcrop']:.1f} "
              f"({seconds:.1f} s)", flush=True)
    return rows


def comparison(rows: list[dict]) -> dict[str, dict]:
    """Per metric: model and held-frame means and the clip-paired margin model - held with its
    95% bootstrap interval (``dtwm_eval.stats``), over the clips where both are defined."""
    from dtwm_eval.stats import paired_difference

    out = {}
    for m in METRICS:
        a = {r["clip_id"]: float(r["model"][m]) for r in rows}
        b = {r["clip_id"]: float(r["trivial"][m]) for r in rows}
        ci = paired_difference(a, b)
        better = ci.high < 0 if m in LOWER else ci.low > 0
        out[m] = {"model": float(np.nanmean(list(a.values()))), "held": float(np.nanmean(list(b.values()))),
                  "margin": ci.mean, "low": ci.low, "high": ci.high, "n": ci.n, "model_better": bool(better)}
    return out


def summarise(table: dict[str, dict]) -> str:
    lines = [f"{'metric':<18}{'model':>10}{'held':>10}{'model - held [95% CI]':>32}  verdict", "-" * 82]
    for m, r in table.items():
        if m == "hand_area_ratio":  # ideal 1: no direction to test
            verdict = "(ideal 1)"
        elif r["model_better"]:
            verdict = "model better"
        elif (r["low"] > 0) if m in LOWER else (r["high"] < 0):
            verdict = "HELD FRAME BETTER"
        else:
            verdict = "not resolved (CI includes 0)"
        ci = f"{r['margin']:+.3f} [{r['low']:+.3f}, {r['high']:+.3f}]"
        lines.append(f"{m:<18}{r['model']:>10.3f}{r['held']:>10.3f}{ci:>32}  {verdict} (n={r['n']})")
    return "\n".join(lines)


def write_results(out: Path, rows: list[dict], table: dict, meta: dict) -> None:
    """``per_clip.csv`` (every metric for model and held frame per clip) and ``summary.json``."""
    import csv

    out.mkdir(parents=True, exist_ok=True)
    with (out / "per_clip.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["clip_id", "seconds"] + [f"{m}_{who}" for m in METRICS for who in ("model", "held")])
        for r in rows:
            w.writerow([r["clip_id"], f"{r['seconds']:.3f}"] +
                       [f"{r[who][m]:.6g}" for m in METRICS for who in ("model", "trivial")])
    (out / "summary.json").write_text(json.dumps({**meta, "comparison": table}, indent=1) + "\n")


def write_contact_sheet(path: Path, predictor, store, rows: list[dict], size=(160, 216)) -> str:
    """Contact sheet (observed | predicted | ground truth) of the clip whose ground-truth hands
    move most between frame K and the last frame (chosen from the truth, not the scores)."""
    import cv2

    from dtwm_data.contact_sheet import contact_sheet
    from dtwm_data.video_io import resize_frames

    k = keys.OBSERVED_K

    def motion(clip_id):
        s = store.load(clip_id, video=False)
        ok = s.centroid_valid[k] & s.centroid_valid[-1]
        return float(np.abs(s.centroids[-1] - s.centroids[k]).sum(-1)[ok].sum()) if ok.any() else 0.0

    clip_id = max((r["clip_id"] for r in rows), key=motion)
    s = store.load(clip_id)
    pred = predict_frames(predictor, s, k, np.asarray(s.video).shape[1:3])
    video = resize_frames(np.asarray(s.video), size)
    sheet = contact_sheet(video[: k + 1], resize_frames(pred, size), video[k + 1:], np.asarray(s.pressure),
                          np.asarray(s.onhand, bool), k)
    cv2.imwrite(str(path), sheet[..., ::-1])
    return clip_id


def main(argv=None) -> int:
    from dtwm_model.inference.predictor import Predictor

    args = parse_args(argv)
    overrides = {k: v for k, v in {"num_inference_steps": args.steps, "guidance_scale": args.guidance,
                                   "world_model": args.world_model, "tactile_scale": args.tactile_scale}.items()
                 if v is not None}
    predictor = Predictor.from_checkpoint(args.checkpoint, **overrides)
    steps = predictor.cfg.sampler.num_inference_steps
    with tempfile.TemporaryDirectory(prefix="dtwm_heldout_") as tmp:
        store = held_out_clips(args.work or Path(tmp), args.episodes, args.seed)
        print(f"{len(store)} held-out clips (synthetic seed {args.seed}); scoring "
              f"{min(len(store), args.max_clips)} with {steps} step(s), at the clips' "
              f"{keys.CACHE_H}x{keys.CACHE_W}")
        rows = evaluate(predictor, store, args.max_clips)
        table = comparison(rows)
        print(summarise(table))
        gates = [m for m in GATES if not table[m]["model_better"]]
        print("all four margins (PSNR, SSIM, IoU, hand_px_kcrop) exclude 0 in the model's favour"
              if not gates else f"NOT shown: {', '.join(gates)}")
        if args.out:
            meta = {"checkpoint": str(args.checkpoint or "bundled"), "seed": args.seed, "episodes": args.episodes,
                    "clips": len(rows), "num_inference_steps": steps, "observed_k": keys.OBSERVED_K,
                    "world_model": predictor.world_model, "tactile_scale": predictor.cfg.sampler.tactile_scale,
                    "resolution": [keys.CACHE_H, keys.CACHE_W]}
            write_results(args.out, rows, table, meta)
            clip = write_contact_sheet(args.out / "contact_sheet.png", predictor, store, rows)
            print(f"per-clip scores, summary and contact sheet ({clip}) -> {args.out}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Options shared by ``dtwm score`` and ``dtwm eval``: what is scored and with which LPIPS."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from ..config import HandMetricConfig, ScoreConfig
from ..lpips_metric import LPIPSMetric, LPIPSWeightsMissing
from ..scoring import ClipScorer

PAPER_BLUR_SIGMAS = (1.0, 2.0, 3.0)
SUMMARY_METRICS = ("lpips", "lpips_hand", "psnr", "ssim", "hand_iou", "flow_dir", "hand_track_px",
                   "release_timing_agree", "sharpness_ratio")


def _window(text: str) -> tuple[int, int]:
    try:
        a, b = (int(x) for x in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--frames wants START:STOP (clip frames, stop exclusive), got {text!r}")
    return a, b


def add_scoring_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("scoring")
    g.add_argument("--frames", type=_window, default=None, metavar="START:STOP",
                   help="scored clip frames, stop exclusive (default 13:49, the 36 predicted frames; "
                        "0:13 scores a reconstruction of the observed frames)")
    g.add_argument("--horizons", type=int, nargs="*", default=None,
                   help="cumulative sub-windows also scored, in frames from the window start (default 8 16 24)")
    g.add_argument("--blur-sigmas", type=float, nargs="*", default=None,
                   help="blur sanity check: Gaussian widths applied to the prediction (paper: 1 2 3)")
    g.add_argument("--photometric-probe", action="store_true",
                   help="PSNR after mean/std matching and with both blurred; contrast/saturation offsets")
    g.add_argument("--sanity", action="store_true", help="shorthand for --blur-sigmas 1 2 3 --photometric-probe")
    g.add_argument("--hand-crop", type=int, default=None, help="hand-behaviour crop side in px (default 96)")
    g.add_argument("--dark-threshold", type=float, default=None,
                   help="grey level below which a crop pixel is glove (default 64)")
    g.add_argument("--score-config", type=Path, default=None,
                   help="JSON ScoreConfig (fields of dtwm_eval.config.ScoreConfig); flags override it")
    g = p.add_argument_group("LPIPS")
    g.add_argument("--alexnet-weights", type=Path, default=None,
                   help="torchvision's alexnet-owt-7be5be79.pth (file or folder; default: "
                        "$TORCH_HOME/hub/checkpoints, i.e. ~/.cache/torch/hub/checkpoints)")
    g.add_argument("--no-lpips", action="store_true", help="score everything except LPIPS and LPIPS_hand")
    g.add_argument("--random-lpips-backbone", action="store_true",
                   help="pipeline checks only: a random AlexNet trunk; columns are named "
                        "'lpips_random_backbone' and never pass for LPIPS")
    g.add_argument("--lpips-device", default=None, help="torch device of LPIPS (default: cuda if available)")
    g.add_argument("--threads", type=int, default=None, help="CPU threads for torch and OpenCV")


def score_config(args) -> ScoreConfig:
    base = json.loads(args.score_config.read_text()) if args.score_config else {}
    cfg = ScoreConfig.from_dict(base).to_dict()
    if args.frames:
        cfg["frame_start"], cfg["frame_stop"] = args.frames
        if args.horizons is None and args.frames != (ScoreConfig.frame_start, ScoreConfig.frame_stop):
            cfg["horizons"] = [h for h in cfg["horizons"] if h < args.frames[1] - args.frames[0]]
    if args.horizons is not None:
        cfg["horizons"] = args.horizons
    if args.sanity:
        cfg["blur_sigmas"], cfg["photometric_probe"] = PAPER_BLUR_SIGMAS, True
    if args.blur_sigmas is not None:
        cfg["blur_sigmas"] = args.blur_sigmas
    if args.photometric_probe:
        cfg["photometric_probe"] = True
    hand = dict(cfg["hand"])
    if args.hand_crop is not None:
        hand["crop_size"] = args.hand_crop
    if args.dark_threshold is not None:
        hand["dark_threshold"] = args.dark_threshold
    cfg["hand"] = HandMetricConfig(**hand)
    return ScoreConfig(**cfg)


def set_threads(n: int | None) -> None:
    if n:
        import cv2
        import torch

        torch.set_num_threads(n)
        cv2.setNumThreads(n)


def build_scorer(args, device: str | None = None) -> ClipScorer:
    """The scorer of these options; exits with the message when the AlexNet weights are absent."""
    import torch

    set_threads(args.threads)
    cfg = score_config(args)
    if args.no_lpips:
        return ClipScorer(cfg, None)
    dev = args.lpips_device or device or ("cuda" if torch.cuda.is_available() else "cpu")
    try:
        metric = LPIPSMetric(args.alexnet_weights, random_backbone=args.random_lpips_backbone,
                             device=dev, batch=cfg.lpips_batch)
    except LPIPSWeightsMissing as e:
        raise SystemExit(f"error: {e}\n(or score without LPIPS: --no-lpips)")
    if args.random_lpips_backbone:
        print("warning: LPIPS with a RANDOM AlexNet trunk; its columns are named "
              "'lpips_random_backbone' and are not LPIPS figures", file=sys.stderr)
    return ClipScorer(cfg, metric)


def print_summary(rows: list[dict], failed: dict[str, str], out: Path, stream=None) -> None:
    """Means of the main metrics over the rows written now, undefined counts, failures."""
    stream = stream or sys.stdout
    print(f"scored {len(rows)} clip(s) -> {out}", file=stream)
    for base in SUMMARY_METRICS:
        cols = [c for c in (rows[0] if rows else {}) if c == base or c == base + "_random_backbone"]
        for c in cols:
            v = np.array([r[c] for r in rows], dtype=np.float64)
            ok = v[np.isfinite(v)]
            extra = f" ({len(v) - len(ok)} undefined)" if len(ok) < len(v) else ""
            mean = f"{ok.mean():.4f}" if len(ok) else "nan"
            print(f"  {c:28s} {mean}{extra}", file=stream)
    if failed:
        print(f"{len(failed)} clip(s) skipped:", file=stream)
        for cid, why in list(failed.items())[:20]:
            print(f"  {cid}: {why}", file=stream)
        if len(failed) > 20:
            print(f"  ... and {len(failed) - 20} more", file=stream)


def write_config(path: Path, scorer: ClipScorer, extra: dict) -> None:
    doc = {"score_config": scorer.config.to_dict(), "lpips_backbone": scorer.backbone,
           "alexnet_weights": str(scorer.lpips.weights_path) if scorer.lpips and scorer.lpips.weights_path else None,
           **extra}
    path.write_text(json.dumps(doc, indent=2, default=str) + "\n")

"""``dtwm predict``: predict clips of a clip cache; write the videos and a contact sheet.

    dtwm predict --clips clips/ --clip-id Home/pour_water/20240501_101500_250/003 --out preds/
    dtwm predict --checkpoint runs/full --transformer Wan2.2-Fun-5B-InP/ --vae Wan2.2_VAE.pth \\
        --text-encoder umt5-xxl/ --device cuda --clips clips/ --split heldout_episodes --max-clips 8 --out preds/

Per clip, under ``<out>/<clip id with '/' -> '__'>/``: ``predicted_frames.npz`` (the 36
predicted frames, lossless: ``frames`` uint8 (36, H, W, 3) RGB and ``frame_index``),
``predicted.mp4`` (the same frames, lossy), ``clip.mp4`` (observed frames then predicted, at the
size of the predicted frames, ``--frames-size``: by default the checkpoint's, as the node publishes),
``contact_sheet.png`` (rows observed | predicted | ground truth, each frame with both hands'
pressure grids beside it) and ``prediction.json`` (prompt, timings, MSE / PSNR against the
ground truth at that size, and the world model that predicted; ``dtwm_model.inference.prediction_io``).
Without ``--checkpoint`` the bundled default is used; ``--world-model`` picks its parts.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from dtwm_data import keys

from .backbone_args import add_backbone_args, backbone_paths


def configure_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--checkpoint", type=Path, default=None, help="checkpoint folder (default: bundled)")
    parser.add_argument("--clips", required=True, type=Path, help="clip cache")
    parser.add_argument("--clip-id", action="append", default=[], help="clip to predict (repeatable)")
    parser.add_argument("--split", default=None, help="predict the clips of this split instead")
    parser.add_argument("--max-clips", type=int, default=None, help="at most this many clips of --split")
    parser.add_argument("--out", required=True, type=Path, help="output folder")
    parser.add_argument("--k", type=int, default=keys.OBSERVED_K, help="last observed pixel frame K")
    parser.add_argument("--steps", type=int, default=None,
                        help="denoising steps (default: the checkpoint's; 1 = the mean prediction)")
    parser.add_argument("--guidance", type=float, default=None, help="guidance scale (default: the checkpoint's)")
    parser.add_argument("--footprint-sigma", type=float, default=None,
                        help="footprint width (default: the checkpoint's)")
    parser.add_argument("--tactile-scale", type=float, default=None,
                        help="lambda; 0: no touch anywhere (pathway off, the motion layer's vision-only twin)")
    parser.add_argument("--world-model", choices=("full", "motion", "held"), default=None,
                        help="which parts predict: full (default), motion (the motion forecast alone, no "
                             "transformer) or held (frame K repeated); the node's world_model parameter")
    parser.add_argument("--seed", type=int, default=None, help="noise seed")
    parser.add_argument("--device", default="cpu", help="cpu | cuda | cuda:N")
    add_backbone_args(parser)
    parser.add_argument("--frames-size", default="checkpoint",
                        help="size of the predicted frames: checkpoint (default: the size the checkpoint "
                             "names, 144x192 for the bundled model, as the node publishes), model, camera "
                             "(the clip's own size) or HxW")
    parser.add_argument("--columns", type=int, default=6, help="frames per contact-sheet row")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _clip_ids(store, args) -> list[str]:
    ids = list(args.clip_id)
    if args.split:
        ids += store.split(args.split)[: args.max_clips]
    if not ids:
        raise ValueError("give --clip-id (repeatable) or --split")
    return ids


def run(args: argparse.Namespace) -> int:
    from tqdm.auto import tqdm

    from dtwm_data.clips import ClipError, ClipStore
    from dtwm_data.frame_size import frames_hw
    from dtwm_model.inference.prediction_io import predict_clip
    from dtwm_model.inference.predictor import Predictor

    overrides = {k: v for k, v in {"num_inference_steps": args.steps, "guidance_scale": args.guidance,
                                   "footprint_sigma": args.footprint_sigma, "tactile_scale": args.tactile_scale,
                                   "seed": args.seed, "world_model": args.world_model}.items() if v is not None}
    try:
        frames_hw(args.frames_size, (1, 1))  # a bad spec fails before the model loads
        store = ClipStore(args.clips)
        ids = _clip_ids(store, args)
        predictor = Predictor.from_checkpoint(args.checkpoint, args.device, **backbone_paths(args), **overrides)
    except (FileNotFoundError, ValueError, KeyError) as exc:
        raise SystemExit(f"dtwm predict: {exc}") from None
    failed = 0
    for clip_id in tqdm(ids, desc="predict", unit="clip", disable=args.no_progress):
        try:
            r = predict_clip(predictor, store, clip_id, args.out, args.k, args.columns, args.frames_size)
            print(f"{clip_id}: PSNR {r['psnr']:.2f} dB, {r['timings']['total']:.2f} s")
        except (ClipError, KeyError, ValueError) as exc:  # a bad clip is reported and skipped
            failed += 1
            print(f"skipped {clip_id}: {exc}", file=sys.stderr)
    print(f"{len(ids) - failed} clip(s) -> {args.out}" + (f", {failed} skipped" if failed else ""))
    return 1 if failed == len(ids) else 0

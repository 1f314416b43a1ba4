"""``dtwm train-motion``: fit a checkpoint's motion layer (hands and camera, ``dtwm_model.inference.motion``).

    dtwm train-motion --checkpoint runs/tiny --corpus corpus/ --clips clips/
    dtwm train-motion --checkpoint runs/tiny --synthetic 600 --clips clips/   # video-free synthetic hands
    dtwm train-motion --checkpoint runs/tiny --corpus corpus/ --clips clips/ --no-touch   # ablation
    dtwm train-motion --checkpoint runs/tiny --corpus corpus/ --clips clips/ --no-spread  # no confidence gate
    dtwm train-motion --checkpoint runs/tiny --clips clips/ --camera-only --camera-context 36  # keep the hands
    dtwm train-motion --checkpoint runs/tiny --synthetic 600 --clips clips/ --vision-twin-only  # add the twin

The hand head learns from every episode of ``--corpus`` (EgoTouch layout; only the joints and
glove streams are read, so a ``video=False`` synthetic corpus serves) or of a video-free
synthetic corpus of ``--synthetic`` episodes written to a temporary folder; the camera forecast
from the clip videos of ``--clips``. Writes ``motion.safetensors`` and ``motion.json`` (config
and held-out figures) into the checkpoint folder, which ``Predictor`` then uses. With
``--camera-only`` the checkpoint's hand head is kept and only the camera forecast is refitted
(for another camera, or other camera settings), with no corpus needed. A layer that reads the
glove comes with its vision-only twin (``motion_vision.*``, what ``tactile_scale=0`` predicts
with; ``--no-vision-twin``: none); ``--vision-twin-only`` fits just the twin of the
checkpoint's layer.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from dtwm_data.commands import standalone_main


def configure_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--checkpoint", required=True, type=Path, help="checkpoint folder to add the layer to")
    src = parser.add_mutually_exclusive_group()
    src.add_argument("--corpus", type=Path, help="episodes whose hand tracks train the hand head")
    src.add_argument("--synthetic", type=int, metavar="N",
                     help="train the hand head on N video-free synthetic episodes instead")
    parser.add_argument("--clips", type=Path,
                        help="clip cache whose videos fit the camera forecast (required unless --vision-twin-only)")
    parser.add_argument("--steps", type=int, default=4000, help="hand head optimizer steps (default 4000)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-touch", action="store_true", help="the hand head does not read the glove (ablation)")
    parser.add_argument("--no-spread", action="store_true",
                        help="no spread head and no confidence gate: every predicted move as predicted")
    parser.add_argument("--confidence-gate", type=float, default=None, metavar="G",
                        help="shrink a move m by |m|^2 / (|m|^2 + G E|error|^2) "
                             "(default: MotionConfig.confidence_gate)")
    parser.add_argument("--fill-unseen", choices=("inpaint", "frame_k"), default=None,
                        help="what fills the never-uncovered pixels behind a moved hand (default: "
                             "MotionConfig.fill_unseen, inpaint; frame_k keeps frame K's ghost hand)")
    parser.add_argument("--no-vision-twin", action="store_true",
                        help="do not fit the vision-only twin (then tactile_scale=0 is refused)")
    parser.add_argument("--vision-twin-only", action="store_true",
                        help="keep the checkpoint's motion layer; fit only its vision-only twin")
    parser.add_argument("--camera-only", action="store_true",
                        help="keep the checkpoint's hand head; refit only the camera forecast on --clips "
                             "(camera settings not given are the checkpoint's own)")
    parser.add_argument("--camera-context", type=int, default=None, metavar="N",
                        help="frames before the observed window the second camera forecast reads "
                             "(default: MotionConfig.camera_context; 0: none)")
    parser.add_argument("--camera-measure-rows", type=int, default=None, metavar="R",
                        help="rows the camera's shifts are measured at (default: MotionConfig.camera_measure_rows)")
    parser.add_argument("--camera-repair", type=float, default=None, metavar="S",
                        help="replace a measured shift farther than S (share of the frame) from its running "
                             "median (default: MotionConfig.camera_repair; 0: none)")


def run(args: argparse.Namespace) -> int:
    from dtwm_model.checkpoint import is_checkpoint
    from dtwm_model.inference.motion import MotionConfig
    from dtwm_model.training.motion_training import MOTION_SEED_OFFSET, synthetic_motion_corpus, train_motion

    if not is_checkpoint(args.checkpoint):
        print(f"dtwm train-motion: {args.checkpoint}: not a checkpoint folder (no config.json)", file=sys.stderr)
        return 2
    camera = {k: v for k, v in (("camera_context", args.camera_context), ("camera_repair", args.camera_repair),
                                ("camera_measure_rows", args.camera_measure_rows)) if v is not None}
    if args.camera_only:
        if args.clips is None:
            print("dtwm train-motion: --camera-only needs --clips", file=sys.stderr)
            return 2
        return _refit_camera(args, camera)
    if args.corpus is None and args.synthetic is None:
        print("dtwm train-motion: one of --corpus or --synthetic is required (or --camera-only)", file=sys.stderr)
        return 2
    if args.vision_twin_only:
        return _fit_twin_only(args)
    if args.clips is None:
        print("dtwm train-motion: --clips is required (the camera forecast is fitted on its videos)", file=sys.stderr)
        return 2
    gate = MotionConfig.confidence_gate if args.confidence_gate is None else args.confidence_gate
    try:
        fill = {} if args.fill_unseen is None else {"fill_unseen": args.fill_unseen}
        cfg = MotionConfig(touch=not args.no_touch, spread=not args.no_spread,
                           confidence_gate=0.0 if args.no_spread else gate, **camera, **fill)
    except ValueError as exc:
        print(f"dtwm train-motion: {exc}", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="dtwm_motion_") as tmp:
        corpus = args.corpus or synthetic_motion_corpus(Path(tmp) / "corpus", args.synthetic, args.seed)
        label = (f"synthetic, {args.synthetic} video-free episodes, seed {MOTION_SEED_OFFSET + args.seed}"
                 if args.synthetic else None)
        figures = train_motion(args.checkpoint, corpus, args.clips, cfg, steps=args.steps, seed=args.seed,
                               corpus_label=label, vision_twin=not args.no_vision_twin)
    print(json.dumps(figures, indent=1))
    return 0


def _label(args: argparse.Namespace) -> str | None:
    from dtwm_model.training.motion_training import MOTION_SEED_OFFSET

    return (f"synthetic, {args.synthetic} video-free episodes, seed {MOTION_SEED_OFFSET + args.seed}"
            if args.synthetic else None)


def _fit_twin_only(args: argparse.Namespace) -> int:
    from dtwm_model.inference.motion import has_motion
    from dtwm_model.training.motion_training import fit_vision_twin, synthetic_motion_corpus

    if not has_motion(args.checkpoint):
        print(f"dtwm train-motion: {args.checkpoint}: --vision-twin-only needs a motion layer "
              "(motion.safetensors and motion.json)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="dtwm_motion_") as tmp:
        corpus = args.corpus or synthetic_motion_corpus(Path(tmp) / "corpus", args.synthetic, args.seed)
        try:
            figures = fit_vision_twin(args.checkpoint, corpus, steps=args.steps, seed=args.seed,
                                      corpus_label=_label(args))
        except ValueError as exc:
            print(f"dtwm train-motion: {exc}", file=sys.stderr)
            return 2
    print(json.dumps(figures, indent=1))
    return 0


def _refit_camera(args: argparse.Namespace, camera: dict) -> int:
    from dtwm_model.inference.motion import has_motion
    from dtwm_model.training.motion_training import refit_camera

    if not has_motion(args.checkpoint):
        print(f"dtwm train-motion: {args.checkpoint}: --camera-only needs a motion layer to keep "
              "(motion.safetensors and motion.json)", file=sys.stderr)
        return 2
    try:
        figures = refit_camera(args.checkpoint, args.clips, **camera)
    except ValueError as exc:
        print(f"dtwm train-motion: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(figures, indent=1))
    return 0


def main(argv: list[str] | None = None) -> int:
    return standalone_main("dtwm train-motion", __doc__, configure_parser, run, argv)

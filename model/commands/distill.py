"""``dtwm distill``: distil a checkpoint's multi-step sampler into a few-step student.

    dtwm distill --clips clips/ --out runs/distilled                 # bundled default as teacher
    dtwm distill --checkpoint runs/tiny --clips clips/ --out runs/tiny --guidance 6 --steps 400
    dtwm distill --clips clips/ --out runs/distilled --steps 400     # resumes runs/distilled

The teacher's files are copied into ``--out`` when it is not already a checkpoint (the training
state excepted), so ``--out`` becomes a checkpoint that carries teacher and student:
``model.safetensors`` beside ``student.safetensors`` (``dtwm_model.training.distill``). A folder that
already has a student resumes it (weights, optimizer, step, cached teacher targets) up to
``--steps``. Method and files: ``dtwm_model.training.distill``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from dtwm_data import keys
from dtwm_data.commands import standalone_main


def configure_parser(parser: argparse.ArgumentParser) -> None:
    from dtwm_model.training.distill import DistillConfig

    d = DistillConfig()
    parser.add_argument("--checkpoint", type=Path, default=None,
                        help="teacher checkpoint (default: the bundled tiny model)")
    parser.add_argument("--clips", required=True, type=Path, help="clip cache of training episodes")
    parser.add_argument("--out", required=True, type=Path,
                        help="checkpoint folder to write (teacher copied in) or to resume")
    parser.add_argument("--split", default=keys.SPLIT_TRAIN,
                        help="clip list under <clips>/splits/ (default train; 'all' = every clip)")
    parser.add_argument("--max-windows", type=int, default=40, help="training windows (clips) used")
    parser.add_argument("--teacher-steps", type=int, default=d.teacher_steps)
    parser.add_argument("--guidance", type=float, default=d.guidance_scale,
                        help="teacher guidance scale folded into the student (paper: 6)")
    parser.add_argument("--draws", type=int, default=d.draws_per_window, help="noise draws per window")
    parser.add_argument("--steps", type=int, default=d.max_steps, help="total optimizer steps")
    parser.add_argument("--batch-size", type=int, default=d.batch_size)
    parser.add_argument("--lr", type=float, default=d.learning_rate)
    parser.add_argument("--save-every", type=int, default=d.save_every)
    parser.add_argument("--seed", type=int, default=d.seed)
    parser.add_argument("--max-minutes", type=float, default=None,
                        help="stop training (saving) after this much wall time")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--no-progress", action="store_true")


def run(args: argparse.Namespace) -> int:
    from dtwm_model.checkpoint import bundled_checkpoint, copy_checkpoint
    from dtwm_model.inference.predictor import Predictor
    from dtwm_model.training.distill import DistillConfig, Distiller, resume_mismatch, training_windows

    copy_checkpoint(args.checkpoint or bundled_checkpoint(), args.out)
    cfg = DistillConfig(teacher_steps=args.teacher_steps, guidance_scale=args.guidance,
                        draws_per_window=args.draws, max_steps=args.steps,
                        batch_size=args.batch_size, learning_rate=args.lr,
                        save_every=args.save_every, seed=args.seed)
    mismatch = resume_mismatch(args.out, cfg)
    if mismatch:
        print(mismatch, file=sys.stderr)
        return 2
    teacher = Predictor.from_checkpoint(args.out, device=args.device, student=False, weights="teacher")
    windows = training_windows(args.clips, args.split, args.max_windows, teacher.cfg.sampler.observed_k)
    distiller = Distiller(teacher, windows, cfg, args.out)
    start = distiller.resume()
    if start:
        print(f"resuming {args.out} at step {start}")
    distiller.make_targets(progress=not args.no_progress)
    seconds = None if args.max_minutes is None else args.max_minutes * 60.0
    state = distiller.train(max_seconds=seconds, progress=not args.no_progress)
    tail = state.losses[-20:]
    print(f"student at step {state.step} ({state.seconds:.0f} s of training), mean loss of the last "
          f"{len(tail)} steps {sum(tail) / max(len(tail), 1):.5f} -> {args.out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    return standalone_main("dtwm distill", __doc__, configure_parser, run, argv)


if __name__ == "__main__":
    sys.exit(main())

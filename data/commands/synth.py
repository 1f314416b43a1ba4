"""``dtwm synth``: write a synthetic corpus in the EgoTouch layout (see ``dtwm_data.synth``)."""

from __future__ import annotations

import argparse
import os
import sys
import time


def _frames(text: str) -> tuple[int, int]:
    try:
        parts = [int(v) for v in text.replace(",", ":").split(":")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--frames-per-episode: expected N or LO:HI, got {text!r}")
    if len(parts) == 1:
        parts = parts * 2
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"--frames-per-episode: expected N or LO:HI, got {text!r}")
    return parts[0], parts[1]


def configure_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, help="corpus root to create (empty or missing)")
    parser.add_argument("--episodes", type=int, default=20, help="number of episodes (default 20)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--frames-per-episode", type=_frames, default=(150, 400), metavar="LO:HI",
                        help="episode length range in frames, or one length (default 150:400)")
    parser.add_argument("--workers", type=int, default=0,
                        help="parallel processes (default 0: one per CPU, at most 8)")
    parser.add_argument("--codec", default="mp4v",
                        help="FourCC of the videos (default mp4v; OpenCV wheels lack H.264)")
    parser.add_argument("--no-video", action="store_true",
                        help="write the tactile and joint streams only (for statistics; "
                             "not a complete corpus)")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace a synthetic corpus already at --out "
                             "(nothing else is deleted)")


def run(args: argparse.Namespace) -> int:
    from dtwm_data.synth import SynthConfig, synthesize_corpus, written_frames

    workers = args.workers or min(os.cpu_count() or 1, 8, args.episodes)
    try:
        config = SynthConfig(episodes=args.episodes, seed=args.seed,
                             frames=tuple(args.frames_per_episode), video=not args.no_video,
                             codec=args.codec, workers=max(1, workers))
    except ValueError as exc:
        print(f"dtwm synth: {exc}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    try:
        paths = synthesize_corpus(args.out, config=config, progress=True, overwrite=args.overwrite)
    except (FileExistsError, RuntimeError) as exc:
        print(f"dtwm synth: {exc}", file=sys.stderr)
        return 1
    frames = sum(written_frames(p) for p in paths)
    scenes = sorted({p.parent.parent.name for p in paths})
    tasks = sorted({p.parent.name for p in paths})
    print(f"wrote {len(paths)} episodes ({frames} frames; scenes {', '.join(scenes)}; "
          f"{len(tasks)} tasks) to {args.out} in {time.perf_counter() - start:.1f} s")
    return 0


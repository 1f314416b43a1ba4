"""``dtwm clips --corpus DIR --out DIR``: plan 49-frame clips and write the clip cache."""

from __future__ import annotations

import argparse
from pathlib import Path

from .. import keys


def configure_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--corpus", required=True, type=Path, help="EgoTouch corpus root")
    parser.add_argument("--out", required=True, type=Path, help="clip cache folder to write")
    parser.add_argument("--workers", type=int, default=1,
                        help="episodes processed in parallel (processes); default 1")
    parser.add_argument("--overwrite", action="store_true",
                        help="rewrite episodes already in the cache (default: reuse them)")
    parser.add_argument("--limit", type=int, default=None, help="process only the first N episodes")
    parser.add_argument("--max-gap", type=int, default=keys.MAX_INTERP_GAP,
                        help="longest joint gap (frames) filled by interpolation")
    parser.add_argument("--interpolation", choices=("area", "linear"), default="area",
                        help="frame resizing (area: anti-aliased, default; linear: faster)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from ..clips import ClipConfig, build_clip_cache
    from ..episode import find_episodes

    if args.workers < 1:
        raise SystemExit("--workers must be >= 1")
    try:
        paths = find_episodes(args.corpus)
    except FileNotFoundError as exc:
        raise SystemExit(str(exc)) from None
    if args.limit is not None:
        paths = paths[: args.limit]
    report = build_clip_cache(args.corpus, args.out,
                              ClipConfig(max_gap=args.max_gap, interpolation=args.interpolation), episodes=paths,
                              overwrite=args.overwrite, workers=args.workers,
                              progress=not args.no_progress)
    print(f"clip cache {report.root}: {report.num_clips} clips from {report.num_episodes} episodes "
          f"({report.reused_episodes} reused), {len(report.skipped)} skipped")
    for s in report.skipped:
        print(f"  skipped: {s['reason']}")
    if report.written_clips:
        print(f"clip planning throughput: {report.clips_per_second:.2f} clips/s "
              f"({report.written_clips} clips in {report.seconds:.1f} s, {args.workers} worker(s))")
    print(f"manifest: {report.root / keys.CLIP_MANIFEST}")
    return 0 if report.num_clips or not paths else 1

"""``dtwm stats --corpus DIR | --clips DIR --out DIR``: channel standardisation statistics over
training frames, the corpus contact/force table (paper, appendix "Contact and force dynamics"),
and the fitted release predictors the ROS node's diagnostics load.

Writes ``channel_stats.json``, ``contact_table.md``, ``contact_table.json`` and
``release_predictor_chunk{1,2}.json`` under ``--out`` (``dtwm_data.corpus_stats``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .. import keys
from .splits import add_split_arguments, split_config


def configure_parser(parser: argparse.ArgumentParser) -> None:
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--corpus", type=Path, help="EgoTouch corpus root (clips are planned in memory)")
    src.add_argument("--clips", type=Path, help="clip cache written by `dtwm clips`")
    parser.add_argument("--out", required=True, type=Path, help="folder for the statistics files")
    parser.add_argument("--split", default=keys.SPLIT_TRAIN,
                        help="clip list to analyse (default train; 'all' = every clip)")
    parser.add_argument("--max-clips", type=int, default=None,
                        help="analyse a seeded random subset of this many clips (the paper: 12,000)")
    parser.add_argument("--n-boot", type=int, default=2000, help="bootstrap draws over episodes")
    parser.add_argument("--n-splits", type=int, default=5, help="GroupKFold folds (episodes as groups)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_split_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from ..corpus_stats import clip_source, corpus_source, write_corpus_stats

    pick = dict(split_cfg=split_config(args), max_clips=args.max_clips, seed=args.seed)
    try:
        ids, source, how = clip_source(args.clips, args.split, **pick) if args.clips \
            else corpus_source(args.corpus, args.split, **pick)
    except (FileNotFoundError, ValueError) as exc:
        raise SystemExit(f"dtwm stats: {exc}") from None
    if not ids:
        raise SystemExit(f"dtwm stats: no clips in {how}")
    print(f"analysing {len(ids)} clips ({how})")
    result = write_corpus_stats(ids, source, how, args.out, n_splits=args.n_splits,
                                n_boot=args.n_boot, seed=args.seed, progress=not args.no_progress)
    if result.release_error is not None:
        print(f"release predictor not fitted: {result.release_error}")
    stats = result.channel_stats
    floored = {h: stats.num_floored(h) for h in keys.HANDS}
    print(f"channel statistics over {stats.count['left']} frames -> "
          f"{Path(args.out) / keys.CHANNEL_STATS_FILE} (channels at the std floor: "
          f"{json.dumps(floored)})")
    print(result.table_md.read_text())
    print(f"table: {result.table_md}, {result.table_json}")
    for p in result.release_predictors:
        print(f"release predictor: {p}")
    return 0

"""``dtwm stats --corpus DIR | --clips DIR --out DIR``: channel standardisation statistics over
training frames, the corpus contact/force table (paper, appendix "Contact and force dynamics"),
and the fitted release predictors the ROS node's diagnostics load.

Writes ``channel_stats.json``, ``contact_table.md``, ``contact_table.json`` and
``release_predictor_chunk{1,2}.json`` under ``--out``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Iterator

import numpy as np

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


# ------------------------------------------------------------------------------ sources
def _select(ids: list[str], args) -> list[str]:
    if args.max_clips is not None and args.max_clips < len(ids):
        pick = np.random.default_rng([args.seed, 7]).permutation(len(ids))[: args.max_clips]
        ids = [ids[i] for i in sorted(pick)]
    return ids


def _clip_source(args) -> tuple[list[str], Iterator[tuple[str, np.ndarray]], str]:
    """(clip ids, iterator of (episode id, (49, 2, 21, 21) pressure), description)."""
    from ..clips import ClipStore
    from ..splits import episodes_from_manifest, make_splits

    store = ClipStore(args.clips)
    if args.split == "all":
        ids, how = list(store.clip_ids), "all clips"
    elif (args.clips / keys.SPLITS_DIR / f"{args.split}.txt").is_file():
        ids, how = store.split(args.split), f"split {args.split!r} of {args.clips / keys.SPLITS_DIR}"
    else:
        result = make_splits(episodes_from_manifest(store.manifest), split_config(args))
        if args.split not in result.lists:
            raise SystemExit(f"dtwm stats: unknown split {args.split!r}")
        ids, how = result.lists[args.split], f"split {args.split!r} computed now (no split files)"
    ids = _select(ids, args)

    def gen():
        for cid in ids:
            a = store.arrays(cid, names=(keys.CLIP_KEY_PRESSURE,))
            yield store.meta(cid)["episode"], a[keys.CLIP_KEY_PRESSURE].astype(np.float32)

    return ids, gen(), how


def _corpus_source(args) -> tuple[list[str], Iterator[tuple[str, np.ndarray]], str]:
    """Clips planned in memory: pass 1 reads the metadata (and skips bad episodes) for the
    splits, pass 2 re-reads the pressure of the chosen clips, so memory stays one episode."""
    from ..clips import clip_id, plan_clips
    from ..episode import iter_episodes
    from ..splits import EpisodeRecord, make_splits

    records, paths, skipped = [], {}, []
    for path, ep, err in iter_episodes(args.corpus, load_raw=False):
        if err is not None:
            skipped.append(str(err))
            continue
        starts = plan_clips(ep.num_frames)
        if not starts:
            skipped.append(f"episode {path}: {ep.num_frames} frames is shorter than one clip")
            continue
        records.append(EpisodeRecord(ep.episode_id, ep.scene, ep.task, ep.start_time,
                                     tuple(clip_id(ep.episode_id, k) for k in range(len(starts)))))
        paths[ep.episode_id] = path
    for s in skipped:
        print(f"  skipped: {s}")
    if not records:
        raise SystemExit(f"dtwm stats: no usable episode in {args.corpus}")
    if args.split == "all":
        ids = [c for r in records for c in r.clip_ids]
    else:
        lists = make_splits(records, split_config(args)).lists
        if args.split not in lists:
            raise SystemExit(f"dtwm stats: unknown split {args.split!r}")
        ids = lists[args.split]
    ids = _select(ids, args)
    wanted: dict[str, list[int]] = {}
    for cid in ids:
        ep_id, k = cid.rsplit("/", 1)
        wanted.setdefault(ep_id, []).append(int(k))

    def gen():
        from ..episode import read_episode

        for ep_id, ks in wanted.items():
            ep = read_episode(paths[ep_id], check_video=False, load_raw=False)
            for k in ks:
                s = k * keys.CLIP_FRAMES
                yield ep_id, ep.pressure[s : s + keys.CLIP_FRAMES]

    return ids, gen(), f"split {args.split!r} of clips planned from {args.corpus}"


# ------------------------------------------------------------------------------ command
def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from ..channels import compute_channel_stats
    from ..contact_stats import (ContactSeries, StatsConfig, contact_table,
                                 fit_release_predictors, write_table)

    try:
        ids, source, how = _clip_source(args) if args.clips else _corpus_source(args)
    except (FileNotFoundError, ValueError) as exc:
        raise SystemExit(f"dtwm stats: {exc}") from None
    if not ids:
        raise SystemExit(f"dtwm stats: no clips in {how}")
    print(f"analysing {len(ids)} clips ({how})")
    parts = []

    def pressures():
        for ep_id, p in tqdm(source, total=len(ids), desc="stats", unit="clip", disable=args.no_progress):
            parts.append(ContactSeries.from_pressure(p[None], [ep_id]))
            yield p

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    channel_stats = compute_channel_stats(pressures())
    channel_stats.save(out / keys.CHANNEL_STATS_FILE)
    series = ContactSeries.concat(parts)
    config = StatsConfig(n_splits=args.n_splits, n_boot=args.n_boot, seed=args.seed)
    table = contact_table(series, config)
    table["source"] = how
    md, js = write_table(table, out)
    saved = []
    try:
        for chunk, pred in fit_release_predictors(series, table, config).items():
            saved.append(pred.save(out / keys.RELEASE_PREDICTOR_FILES[chunk]))
    except ValueError as exc:  # e.g. no release at all in a tiny corpus
        print(f"release predictor not fitted: {exc}")
    floored = {h: channel_stats.num_floored(h) for h in keys.HANDS}
    print(f"channel statistics over {channel_stats.count['left']} frames -> "
          f"{out / keys.CHANNEL_STATS_FILE} (channels at the std floor: {json.dumps(floored)})")
    print(md.read_text())
    print(f"table: {md}, {js}")
    for p in saved:
        print(f"release predictor: {p}")
    return 0

"""``dtwm splits --clips DIR``: write the split lists of a clip cache and print their counts."""

from __future__ import annotations

import argparse
from pathlib import Path

from .. import keys


def add_split_arguments(parser: argparse.ArgumentParser) -> None:
    """The SplitConfig options (shared with ``dtwm stats``, which may compute splits itself)."""
    g = parser.add_argument_group("held-out selection")
    g.add_argument("--seed", type=int, default=0, help="seed of every random choice (default 0)")
    g.add_argument("--paper", action="store_true",
                   help="the paper's counts: 73 held-out Home sessions, 3,000 session-heldout clips")
    g.add_argument("--heldout-scenes", default="Home",
                   help="comma-separated scenes evaluation episodes come from, or 'all' (default Home)")
    g.add_argument("--heldout-fraction", type=float, default=None,
                   help="share of eligible sessions held out (default 0.25)")
    g.add_argument("--heldout-sessions", type=int, default=None, help="number of sessions held out")
    g.add_argument("--heldout-episodes", default=None,
                   help="explicit evaluation episodes: a file with one episode id per line, or a "
                        "comma-separated list of ids (<scene>/<task>/<episode>)")
    g.add_argument("--session-gap", type=float, default=keys.SESSION_GAP_S,
                   help="start times at most this many seconds apart chain into a session (300)")
    g.add_argument("--session-heldout-max-clips", type=int, default=None,
                   help="subsample the session-heldout split to this many clips")
    g.add_argument("--training-episodes", type=int, default=None,
                   help="long training episodes giving their last clips to the training-episode "
                        "split (default: a tenth of the long ones; the paper: 100)")
    g.add_argument("--training-episode-clips", type=int, default=2,
                   help="at most this many clips from the end of each of those episodes")
    g.add_argument("--tiers", type=Path, default=None,
                   help="task -> tier file (JSON or CSV); default: the shipped mapping")


def _episode_list(value: str | None) -> tuple[str, ...]:
    if not value:
        return ()
    path = Path(value)
    if path.is_file():
        lines = path.read_text().splitlines()
        return tuple(ln.strip() for ln in lines if ln.strip() and not ln.startswith("#"))
    return tuple(v.strip() for v in value.split(",") if v.strip())


def split_config(args: argparse.Namespace):
    from ..splits import SplitConfig

    scenes = None if args.heldout_scenes.strip().lower() == "all" else tuple(
        s.strip() for s in args.heldout_scenes.split(",") if s.strip())
    values = dict(seed=args.seed, session_gap_s=args.session_gap, heldout_scenes=scenes,
                  heldout_episodes=_episode_list(args.heldout_episodes),
                  training_episode_clips=args.training_episode_clips)
    for arg, name in (("heldout_sessions", "heldout_sessions"), ("heldout_fraction", "heldout_fraction"),
                      ("session_heldout_max_clips", "session_heldout_max_clips"),
                      ("training_episodes", "training_episode_count")):
        if getattr(args, arg) is not None:
            values[name] = getattr(args, arg)
    return SplitConfig.paper(**values) if args.paper else SplitConfig(**values)


def configure_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--clips", required=True, type=Path, help="clip cache written by `dtwm clips`")
    add_split_arguments(parser)


def print_counts(result) -> None:
    counts = result.counts()
    print(f"{len(result.sessions)} sessions, {len(result.heldout_sessions)} held out "
          f"({len(result.eval_episodes)} evaluation episodes)")
    for name in (keys.SPLIT_TRAIN, keys.SPLIT_HELDOUT_EPISODES, keys.SPLIT_TRAINING_EPISODES,
                 "discarded", keys.SPLIT_SESSION_HELDOUT + "_all", keys.SPLIT_SESSION_HELDOUT):
        print(f"  {name:<24} {counts.get(name, 0):>7} clips")
    for split in (keys.SPLIT_SESSION_HELDOUT, keys.SPLIT_HELDOUT_EPISODES):
        tiers = ", ".join(f"{t} {counts.get(f'{split}_{t}', 0)}" for t in keys.TASK_TIERS)
        print(f"  {split} by tier: {tiers} (ID {counts.get(f'{split}_id', 0)}, "
              f"OOD {counts.get(f'{split}_ood', 0)})")
    if result.unknown_tasks:
        print(f"  {len(result.unknown_tasks)} held-out tasks have no tier (in neither ID nor OOD); "
              f"add them to the tier file: {', '.join(result.unknown_tasks)}")


def run(args: argparse.Namespace) -> int:
    from ..clips import read_manifest
    from ..splits import episodes_from_manifest, load_task_tiers, make_splits, write_splits

    try:
        manifest = read_manifest(args.clips)
        config = split_config(args)
        result = make_splits(episodes_from_manifest(manifest), config, load_task_tiers(args.tiers))
    except (FileNotFoundError, ValueError) as exc:
        raise SystemExit(f"dtwm splits: {exc}") from None
    out = write_splits(result, args.clips)
    print(f"splits written to {out}")
    print_counts(result)
    return 0

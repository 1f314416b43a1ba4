"""Corpus statistics: channel standardisation, the contact/force table (paper, appendix
"Contact and force dynamics") and the release predictors the ROS node's diagnostics load.

``write_corpus_stats`` writes ``channel_stats.json``, ``contact_table.md``,
``contact_table.json`` and ``release_predictor_chunk{1,2}.json`` into a folder from an iterator
of clip pressures; ``clip_source`` / ``corpus_source`` give that iterator over a clip cache or
an EgoTouch corpus; ``stats_from_clips`` is both for a clip cache (``train_default``).
``dtwm stats`` (``dtwm_data.commands.stats``) parses arguments and calls these.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np

from . import keys
from .channels import ChannelStats

Source = tuple[list[str], Iterator[tuple[str, np.ndarray]], str]
"""(clip ids, iterator of (episode id, (49, 2, 21, 21) pressure), description)."""


@dataclass
class CorpusStats:
    """What ``write_corpus_stats`` wrote."""

    channel_stats: ChannelStats
    """The standardisation statistics (saved as ``channel_stats.json``)."""
    table_md: Path
    """The contact table, markdown."""
    table_json: Path
    """The contact table, JSON."""
    release_predictors: list[Path] = field(default_factory=list)
    """Release predictor files written (none when the corpus has no release)."""
    release_error: str | None = None
    """Why no release predictor was fitted, if none was."""


def select_clips(ids: list[str], max_clips: int | None, seed: int) -> list[str]:
    """A seeded random subset of at most ``max_clips`` clip ids, in their original order."""
    if max_clips is not None and max_clips < len(ids):
        pick = np.random.default_rng([seed, 7]).permutation(len(ids))[: max_clips]
        ids = [ids[i] for i in sorted(pick)]
    return ids


def clip_source(clips: Path, split: str = "all", split_cfg=None, max_clips: int | None = None,
                seed: int = 0) -> Source:
    """The pressure of a clip cache's ``split`` ('all', a split file, or computed now with
    ``split_cfg``, a ``SplitConfig``). Raises ValueError for an unknown split."""
    from .clips import ClipStore
    from .splits import SplitConfig, episodes_from_manifest, make_splits

    clips = Path(clips)
    store = ClipStore(clips)
    if split == "all":
        ids, how = list(store.clip_ids), "all clips"
    elif (clips / keys.SPLITS_DIR / f"{split}.txt").is_file():
        ids, how = store.split(split), f"split {split!r} of {clips / keys.SPLITS_DIR}"
    else:
        result = make_splits(episodes_from_manifest(store.manifest), split_cfg or SplitConfig(seed=seed))
        if split not in result.lists:
            raise ValueError(f"unknown split {split!r}")
        ids, how = result.lists[split], f"split {split!r} computed now (no split files)"
    ids = select_clips(ids, max_clips, seed)

    def gen():
        for cid in ids:
            a = store.arrays(cid, names=(keys.CLIP_KEY_PRESSURE,))
            yield store.meta(cid)["episode"], a[keys.CLIP_KEY_PRESSURE].astype(np.float32)

    return ids, gen(), how


def corpus_source(corpus: Path, split: str = "all", split_cfg=None, max_clips: int | None = None,
                  seed: int = 0) -> Source:
    """Clips planned in memory: pass 1 reads the metadata (and skips bad episodes, printing
    each) for the splits, pass 2 re-reads the pressure of the chosen clips, so memory stays one
    episode. Raises ValueError when no episode is usable or the split is unknown."""
    from .clips import clip_id, plan_clips
    from .episode import iter_episodes
    from .splits import EpisodeRecord, SplitConfig, make_splits

    records, paths, skipped = [], {}, []
    for path, ep, err in iter_episodes(corpus, load_raw=False):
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
        raise ValueError(f"no usable episode in {corpus}")
    if split == "all":
        ids = [c for r in records for c in r.clip_ids]
    else:
        lists = make_splits(records, split_cfg or SplitConfig(seed=seed)).lists
        if split not in lists:
            raise ValueError(f"unknown split {split!r}")
        ids = lists[split]
    ids = select_clips(ids, max_clips, seed)
    wanted: dict[str, list[int]] = {}
    for cid in ids:
        ep_id, k = cid.rsplit("/", 1)
        wanted.setdefault(ep_id, []).append(int(k))

    def gen():
        from .episode import read_episode

        for ep_id, ks in wanted.items():
            ep = read_episode(paths[ep_id], check_video=False, load_raw=False)
            for k in ks:
                s = k * keys.CLIP_FRAMES
                yield ep_id, ep.pressure[s : s + keys.CLIP_FRAMES]

    return ids, gen(), f"split {split!r} of clips planned from {corpus}"


def synth_source(episodes: int, seed: int) -> Source:
    """The clips of a synthetic corpus simulated in memory (``synth.simulate_episode``, no video
    and no files): the same pressure grids ``dtwm synth`` writes and the reader returns, cut at
    the clip cache's starts. For the world's statistics table without writing a corpus."""
    from .clips import clip_id, plan_clips
    from .synth import SynthConfig, plan_corpus, simulate_episode

    config = SynthConfig(episodes=episodes, seed=seed, video=False)
    plans = plan_corpus(config)
    ids = [clip_id(str(p.relpath), k) for p in plans for k in range(len(plan_clips(p.num_frames)))]

    def gen():
        for plan in plans:
            content = simulate_episode(plan, config)
            pressure = np.stack([content.grids[h] for h in keys.HANDS], axis=1)  # (T, 2, 21, 21)
            for s in plan_clips(plan.num_frames):
                yield str(plan.relpath), pressure[s:s + keys.CLIP_FRAMES]

    return ids, gen(), f"all clips of {episodes} simulated episodes (seed {seed})"


def write_corpus_stats(ids: list[str], source: Iterator[tuple[str, np.ndarray]], how: str,
                       out: Path, *, n_splits: int = 5, n_boot: int = 2000, seed: int = 0,
                       progress: bool = True) -> CorpusStats:
    """Channel statistics, the contact table and the release predictors of ``source`` (a
    ``Source``'s iterator over ``ids``), written into ``out``."""
    from tqdm import tqdm

    from .channels import compute_channel_stats
    from .contact_stats import ContactSeries, StatsConfig, contact_table, fit_release_predictors, write_table

    parts = []

    def pressures():
        for ep_id, p in tqdm(source, total=len(ids), desc="stats", unit="clip", disable=not progress):
            parts.append(ContactSeries.from_pressure(p[None], [ep_id]))
            yield p

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    channel_stats = compute_channel_stats(pressures())
    channel_stats.save(out / keys.CHANNEL_STATS_FILE)
    series = ContactSeries.concat(parts)
    config = StatsConfig(n_splits=n_splits, n_boot=n_boot, seed=seed)
    table = contact_table(series, config)
    table["source"] = how
    md, js = write_table(table, out)
    result = CorpusStats(channel_stats, md, js)
    try:
        for chunk, pred in fit_release_predictors(series, table, config).items():
            result.release_predictors.append(pred.save(out / keys.RELEASE_PREDICTOR_FILES[chunk]))
    except ValueError as exc:  # e.g. no release at all in a tiny corpus
        result.release_error = str(exc)
    return result


def stats_from_clips(clips: Path, out: Path, *, split: str = "all", n_boot: int = 2000,
                     seed: int = 0, progress: bool = True) -> CorpusStats:
    """``write_corpus_stats`` over a clip cache's ``split``."""
    ids, source, how = clip_source(clips, split, seed=seed)
    if not ids:
        raise ValueError(f"no clips in {how}")
    return write_corpus_stats(ids, source, how, out, n_boot=n_boot, seed=seed, progress=progress)

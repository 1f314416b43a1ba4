"""The paper's splits of a clip cache (appendix "Dataset and preprocessing", Splits and
"In-distribution and out-of-distribution tasks").

Protocol, on episode metadata only (scene, task, start time, clip ids in temporal order):

1. **Sessions.** Episodes of the same scene and task, sorted by start time, are chained into one
   recording session while consecutive start times are at most ``session_gap_s`` (300 s) apart;
   a gap of exactly 300 s still chains.
2. **Held-out sessions.** Evaluation episodes are drawn from ``heldout_scenes`` (the paper: Home):
   either an explicit list of episodes, or a count / fraction of the eligible sessions chosen by
   the seed, with ``eval_episodes_per_session`` evaluation episodes from each. Every episode that
   shares a session with an evaluation episode is removed from training (the session holdout).
3. **Held-out-episode split**: the first clip of each evaluation episode.
4. **Session-heldout split**: the clips of all removed episodes (optionally a seeded subsample
   of ``session_heldout_max_clips``, the paper's 3,000 of 4,704); divided into ID/OOD by task tier.
5. **Training-episode split**: from ``training_episode_count`` (or a fraction of the) long
   training episodes (seeded choice), at most the last ``training_episode_clips`` clips, with ``training_episode_gap``
   clips before them discarded, so no evaluation clip is adjacent to a training clip.
6. **Train**: every other clip of the non-removed episodes.

Every random choice uses its own generator derived from ``(seed, purpose)`` over sorted ids, so
the lists are a pure function of the metadata and the config, and changing one count does not
reshuffle another choice. Lists are written as plain text, one clip id per line.
"""

from __future__ import annotations

import csv
import json
import math
import zlib
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from datetime import datetime
from importlib import resources
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np

from . import keys
from .config_base import ConfigBase, at_least, check_fields, within

_PURPOSE = {"sessions": 1, "eval_episode": 2, "training_episodes": 3, "session_subsample": 4}


# ------------------------------------------------------------------------------ metadata
@dataclass(frozen=True)
class EpisodeRecord:
    """What the split logic needs to know about one episode of the clip cache."""

    episode: str
    """Episode id, ``<scene>/<task>/<folder name>``."""
    scene: str
    """Scene name (Home, Office, ...)."""
    task: str
    """Task folder name (underscores)."""
    start_time: datetime
    """Recording start, from the episode folder name."""
    clip_ids: tuple[str, ...]
    """The episode's clips in temporal order."""

    def __post_init__(self):
        if not self.clip_ids:
            raise ValueError(f"episode {self.episode}: no clips")


def episodes_from_manifest(manifest: Mapping) -> list[EpisodeRecord]:
    """Episode records from a clip-cache manifest (``clips.read_manifest`` or the JSON dict)."""
    by_episode: dict[str, list[tuple[int, str]]] = defaultdict(list)
    for clip in manifest["clips"]:
        by_episode[clip["episode"]].append((int(clip["start_frame"]), clip["id"]))
    out = []
    for ep in manifest["episodes"]:
        clips = sorted(by_episode.get(ep["episode"], []))
        if not clips:
            continue
        out.append(
            EpisodeRecord(
                episode=ep["episode"],
                scene=ep["scene"],
                task=ep["task"],
                start_time=datetime.fromisoformat(ep["start_time"]),
                clip_ids=tuple(cid for _, cid in clips),
            )
        )
    return out


# ------------------------------------------------------------------------------- config
@dataclass
class SplitConfig(ConfigBase):
    """How the held-out material is chosen. Defaults follow the paper where it says."""

    seed: int = 0
    """Seed of every random choice (sessions, evaluation episodes, training episodes)."""
    session_gap_s: float = keys.SESSION_GAP_S
    """Consecutive start times at most this far apart (seconds) chain into one session."""
    heldout_scenes: tuple[str, ...] | None = ("Home",)
    """Scenes evaluation episodes are drawn from (the paper: Home); None = every scene."""
    heldout_episodes: tuple[str, ...] = ()
    """Explicit evaluation episodes (ids); when given, count and fraction are ignored."""
    heldout_sessions: int | None = None
    """Number of eligible sessions to hold out (the paper: 73); overrides the fraction."""
    heldout_fraction: float = 0.25
    """Share of eligible sessions to hold out when no count or list is given (at least one)."""
    eval_episodes_per_session: int = 1
    """Evaluation episodes drawn from each held-out session (their first clips form the
    held-out-episode split)."""
    session_heldout_max_clips: int | None = None
    """Subsample the session-heldout split to this many clips (the paper: 3,000); None = all."""
    training_episode_count: int | None = None
    """Long training episodes that give up their last clips to the training-episode split
    (the paper: 100); None = ``training_episode_fraction`` of the long training episodes."""
    training_episode_fraction: float = 0.1
    """Share of the long training episodes used when no count is given (at least one)."""
    training_episode_clips: int = 2
    """At most this many clips from the end of each such episode."""
    training_episode_gap: int = 1
    """Clips discarded between the training portion and the evaluation clips."""
    long_episode_min_clips: int | None = None
    """An episode is long with at least this many clips; None = evaluation clips + gap + 1
    (so at least one clip stays in training)."""

    def __post_init__(self):
        def count(v) -> bool:  # an optional count
            return v is None or v >= 0

        rules = {
            **at_least(self, 0, "session_gap_s"), **within(self, 0, 1, "heldout_fraction", closed="left"),
            "heldout_sessions": (count(self.heldout_sessions), "must be >= 0 (or None)"),
            "session_heldout_max_clips": (count(self.session_heldout_max_clips), "must be >= 0 (or None)"),
            **at_least(self, 1, "eval_episodes_per_session"),
            "training_episode_count": (count(self.training_episode_count), "must be >= 0 (or None)"),
            **within(self, 0, 1, "training_episode_fraction"),
            **at_least(self, 1, "training_episode_clips"), **at_least(self, 0, "training_episode_gap"),
            "long_episode_min_clips": (
                self.long_episode_min_clips is None or self.long_episode_min_clips >= self.training_episode_gap + 2,
                f"must leave one training clip, the gap and one evaluation clip "
                f"(>= {self.training_episode_gap + 2})"),
        }
        check_fields(self, rules)
        if self.heldout_scenes is not None:
            self.heldout_scenes = tuple(self.heldout_scenes)
        self.heldout_episodes = tuple(self.heldout_episodes)

    @property
    def min_long_clips(self) -> int:
        if self.long_episode_min_clips is not None:
            return self.long_episode_min_clips
        return self.training_episode_clips + self.training_episode_gap + 1

    @classmethod
    def paper(cls, **overrides) -> "SplitConfig":
        """The paper's counts: 73 Home sessions, 3,000 session-heldout clips, 100 x 2 clips."""
        values = dict(heldout_sessions=73, session_heldout_max_clips=3000, training_episode_count=100)
        values.update(overrides)
        return cls(**values)


# ----------------------------------------------------------------------------- sessions
def find_sessions(episodes: Iterable[EpisodeRecord], gap_s: float = keys.SESSION_GAP_S) -> dict[str, list[str]]:
    """``{session_id: [episode ids in start order]}``; session id = ``<scene>/<task>/#<n>``.

    A session is a maximal chain of same-scene, same-task episodes whose consecutive start times
    are at most ``gap_s`` apart (inclusive), so A-B and B-C within the gap join A, B and C even
    when A and C are further apart.
    """
    groups: dict[tuple[str, str], list[EpisodeRecord]] = defaultdict(list)
    for ep in episodes:
        groups[(ep.scene, ep.task)].append(ep)
    sessions: dict[str, list[str]] = {}
    for (scene, task), eps in sorted(groups.items()):
        eps = sorted(eps, key=lambda e: (e.start_time, e.episode))
        chains = [[eps[0].episode]]
        for prev, cur in zip(eps, eps[1:]):
            if (cur.start_time - prev.start_time).total_seconds() <= gap_s:
                chains[-1].append(cur.episode)
            else:
                chains.append([cur.episode])
        for n, chain in enumerate(chains):
            sessions[f"{scene}/{task}/#{n}"] = chain
    return sessions


def _rng(seed: int, purpose: str) -> np.random.Generator:
    return np.random.default_rng([int(seed), _PURPOSE[purpose]])


def _choose(items: Sequence[str], n: int, seed: int, purpose: str) -> list[str]:
    """``n`` items of ``items`` (sorted first), chosen by the seed; returned sorted."""
    items = sorted(items)
    n = max(0, min(n, len(items)))
    picked = _rng(seed, purpose).permutation(len(items))[:n]
    return sorted(items[i] for i in picked)


# ------------------------------------------------------------------------------- tiers
@dataclass
class TaskTiers:
    """Task name -> tier in ``keys.TASK_TIERS`` (same, near_duplicate, related, ood)."""

    mapping: dict[str, str]
    """Normalised task name -> tier."""
    source: str = "<memory>"
    """Where the mapping came from (for reports)."""

    def __post_init__(self):
        bad = {t: v for t, v in self.mapping.items() if v not in keys.TASK_TIERS}
        if bad:
            raise ValueError(f"{self.source}: tiers must be one of {keys.TASK_TIERS}, got {bad}")
        self.mapping = {normalize_task(t): v for t, v in self.mapping.items()}

    def tier(self, task: str) -> str | None:
        return self.mapping.get(normalize_task(task))


def normalize_task(task: str) -> str:
    """Compare task names case-, underscore-, hyphen- and space-insensitively."""
    return " ".join(task.lower().replace("_", " ").replace("-", " ").split())


def default_tiers_path() -> Path:
    return Path(str(resources.files("dtwm_data") / "tiers" / "default.json"))


def load_task_tiers(path: str | Path | None = None) -> TaskTiers:
    """Read a task-tier file: JSON ``{task: tier}``, JSON ``{tier: [tasks]}``, JSON with a
    ``"tiers"`` key holding either, or CSV with columns ``task,tier``. None = the shipped default."""
    path = Path(path) if path is not None else default_tiers_path()
    try:
        text = path.read_text()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read task-tier file ({exc})") from exc
    if path.suffix.lower() == ".csv":
        rows = list(csv.DictReader(text.splitlines()))
        if rows and not {"task", "tier"} <= set(rows[0]):
            raise ValueError(f"{path}: CSV needs columns 'task' and 'tier', got {list(rows[0])}")
        return TaskTiers({r["task"].strip(): r["tier"].strip() for r in rows}, str(path))
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON ({exc})") from exc
    if isinstance(data, dict) and isinstance(data.get("tiers"), dict):
        data = data["tiers"]
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a JSON object of task -> tier")
    mapping: dict[str, str] = {}
    for k, v in data.items():
        if k.startswith("_"):  # "_comment" and similar keys are notes
            continue
        if isinstance(v, list):  # grouped form {tier: [tasks]}
            mapping.update({task: k for task in v})
        elif isinstance(v, str):
            mapping[k] = v
        else:
            raise ValueError(f"{path}: entry {k!r} must be a tier name or a list of tasks")
    return TaskTiers(mapping, str(path))


# ------------------------------------------------------------------------------ result
@dataclass
class SplitResult:
    """The split lists plus what a report needs."""

    lists: dict[str, list[str]]
    """Split name -> clip ids (sorted)."""
    sessions: dict[str, list[str]]
    """Session id -> episode ids."""
    heldout_sessions: list[str]
    """Sessions removed from training."""
    eval_episodes: list[str]
    """Episodes whose first clip forms the held-out-episode split."""
    training_episodes: list[str]
    """Long training episodes that gave up their last clips."""
    task_tier: dict[str, str]
    """Held-out task -> tier: 'same' when the task occurs in training, else the tier file's."""
    unknown_tasks: list[str]
    """Held-out tasks neither in the tier file nor in training (in neither ID nor OOD)."""
    config: SplitConfig = field(default_factory=SplitConfig)

    def counts(self) -> dict[str, int]:
        return {name: len(ids) for name, ids in self.lists.items()}

    def summary(self) -> dict:
        cfg = self.config.to_dict()
        return {
            "config": cfg,
            "counts": self.counts(),
            "sessions": len(self.sessions),
            "heldout_sessions": self.heldout_sessions,
            "eval_episodes": self.eval_episodes,
            "training_episodes": self.training_episodes,
            "task_tier": self.task_tier,
            "unknown_tasks": self.unknown_tasks,
        }


# ------------------------------------------------------------------------------- logic
def _pick_eval_episodes(
    episodes: dict[str, EpisodeRecord], sessions: dict[str, list[str]], config: SplitConfig
) -> tuple[list[str], list[str]]:
    """(evaluation episodes, held-out session ids)."""
    session_of = {ep: sid for sid, eps in sessions.items() for ep in eps}
    if config.heldout_episodes:
        missing = [e for e in config.heldout_episodes if e not in episodes]
        if missing:
            raise ValueError(f"held-out episodes not in the clip cache: {missing}")
        evals = sorted(set(config.heldout_episodes))
        return evals, sorted({session_of[e] for e in evals})
    scenes = config.heldout_scenes
    eligible = [s for s, eps in sessions.items() if scenes is None or episodes[eps[0]].scene in scenes]
    if not eligible:
        raise ValueError(
            f"no session in scenes {scenes} to hold out (corpus scenes: "
            f"{sorted({e.scene for e in episodes.values()})}); choose other held-out scenes"
        )
    if config.heldout_sessions is not None:
        n = config.heldout_sessions
    else:
        n = max(1, math.floor(config.heldout_fraction * len(eligible) + 0.5))
    # Keep at least one session for training: holding out everything leaves nothing to train on.
    n = min(n, len(sessions) - 1)
    chosen = _choose(eligible, n, config.seed, "sessions")
    evals = []
    for sid in chosen:
        evals += _choose(sessions[sid], config.eval_episodes_per_session, config.seed + hash_id(sid), "eval_episode")
    return sorted(evals), chosen


def hash_id(text: str) -> int:
    """A stable (process-independent) integer for an id; Python's hash() is salted per run."""
    return zlib.crc32(text.encode("utf-8"))


def _tiers_for(heldout_tasks: set[str], train_tasks: set[str], tiers: TaskTiers | None):
    task_tier, unknown = {}, []
    train_norm = {normalize_task(t) for t in train_tasks}
    for task in sorted(heldout_tasks):
        if normalize_task(task) in train_norm:
            tier = "same"  # a fact of this split, whatever the file says
        else:
            tier = tiers.tier(task) if tiers is not None else None
        if tier is None:
            unknown.append(task)
        else:
            task_tier[task] = tier
    return task_tier, unknown


def make_splits(
    episodes: Sequence[EpisodeRecord], config: SplitConfig | None = None, tiers: TaskTiers | None = None
) -> SplitResult:
    """Compute every split list from episode metadata (see the module docstring)."""
    config = config or SplitConfig()
    by_id = {e.episode: e for e in episodes}
    if len(by_id) != len(episodes):
        dup = [k for k, v in Counter(e.episode for e in episodes).items() if v > 1]
        raise ValueError(f"duplicate episode ids: {dup}")
    if not by_id:
        raise ValueError("no episodes with clips: nothing to split")
    sessions = find_sessions(by_id.values(), config.session_gap_s)
    evals, held_sessions = _pick_eval_episodes(by_id, sessions, config)
    removed = sorted({ep for sid in held_sessions for ep in sessions[sid]})
    removed_set = set(removed)
    kept = sorted(set(by_id) - removed_set)

    long_eps = [e for e in kept if len(by_id[e].clip_ids) >= config.min_long_clips]
    n_train_eps = config.training_episode_count
    if n_train_eps is None:
        n_train_eps = max(1, math.floor(config.training_episode_fraction * len(long_eps) + 0.5)) if long_eps else 0
    train_eps = _choose(long_eps, n_train_eps, config.seed, "training_episodes")
    train_eps_set = set(train_eps)
    lists: dict[str, list[str]] = defaultdict(list)
    for name in (keys.SPLIT_TRAIN, keys.SPLIT_TRAINING_EPISODES, "discarded"):
        lists[name] = []  # written even when empty, so every run has the same files
    for ep in kept:
        clips = list(by_id[ep].clip_ids)
        if ep in train_eps_set:
            n_eval = min(config.training_episode_clips, len(clips) - config.training_episode_gap - 1)
            cut = len(clips) - n_eval
            lists[keys.SPLIT_TRAINING_EPISODES] += clips[cut:]
            lists["discarded"] += clips[cut - config.training_episode_gap : cut]
            clips = clips[: cut - config.training_episode_gap]
        lists[keys.SPLIT_TRAIN] += clips
    lists[keys.SPLIT_HELDOUT_EPISODES] = [by_id[e].clip_ids[0] for e in evals]
    all_removed = [c for e in removed for c in by_id[e].clip_ids]
    lists[keys.SPLIT_SESSION_HELDOUT + "_all"] = all_removed
    if config.session_heldout_max_clips is not None:
        all_removed = _choose(all_removed, config.session_heldout_max_clips, config.seed, "session_subsample")
    lists[keys.SPLIT_SESSION_HELDOUT] = all_removed

    task_of_clip = {c: by_id[e].task for e in by_id for c in by_id[e].clip_ids}
    train_tasks = {by_id[e].task for e in kept}
    task_tier, unknown = _tiers_for({by_id[e].task for e in removed}, train_tasks, tiers)
    for split in (keys.SPLIT_SESSION_HELDOUT, keys.SPLIT_HELDOUT_EPISODES):
        for tier in keys.TASK_TIERS:
            lists[f"{split}_{tier}"] = [c for c in lists[split] if task_tier.get(task_of_clip[c]) == tier]
        lists[f"{split}_id"] = [c for c in lists[split] if task_tier.get(task_of_clip[c]) in keys.ID_TIERS]
    ordered = {name: sorted(ids) for name, ids in sorted(lists.items())}
    return SplitResult(
        lists=ordered,
        sessions=sessions,
        heldout_sessions=held_sessions,
        eval_episodes=evals,
        training_episodes=train_eps,
        task_tier=task_tier,
        unknown_tasks=unknown,
        config=config,
    )


# -------------------------------------------------------------------------------- files
def write_splits(result: SplitResult, clips_root: str | Path) -> Path:
    """Write ``<clips_root>/splits/<name>.txt`` (one clip id per line) and ``summary.json``."""
    out = Path(clips_root) / keys.SPLITS_DIR
    out.mkdir(parents=True, exist_ok=True)
    for name, ids in result.lists.items():
        (out / f"{name}.txt").write_text("".join(f"{cid}\n" for cid in ids))
    (out / keys.SPLIT_SUMMARY).write_text(json.dumps(result.summary(), indent=1, default=str) + "\n")
    return out


def read_split(clips_root: str | Path, name: str) -> list[str]:
    """Clip ids of split ``name`` of a clip cache (blank lines and ``#`` comments ignored)."""
    path = Path(clips_root) / keys.SPLITS_DIR / f"{name}.txt"
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        raise FileNotFoundError(f"{path}: split {name!r} not found; run `dtwm splits --clips {clips_root}`") from exc
    return [ln.strip() for ln in lines if ln.strip() and not ln.lstrip().startswith("#")]

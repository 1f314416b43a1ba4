"""Fitting the slip and release warning (``dtwm_data.slip_warning``) for a checkpoint.

    .venv/bin/python -m dtwm_data.slip_fit --episodes 300 --seed 0 --out model/default

Simulates a synthetic corpus (events, pressure and detected joints; no video is rendered),
cuts every window of 13 frames ending at K = 12, 12 + stride, ... whose 2 s future lies inside
the episode, labels it with the hand's next let-go and slip (the world's recorded events,
``slip_warning.content_events``), and
fits the touch detector and its vision-only twin on the same windows. One episode in
``1 / holdout`` (by index) is held out: the fit report's AUCs and the operating thresholds come
from those episodes only, never from the windows fitted on. Both detectors are written into the
checkpoint folder (``slip_warning.WARNING_FILES``) beside the release predictors.
"""

from __future__ import annotations

import argparse
import zlib
from dataclasses import dataclass
from pathlib import Path
from statistics import NormalDist

import numpy as np

from . import keys
from .channels import pressure_contact
from .config_base import ConfigBase, at_least, check_fields, within
from .contact_stats import weighted_auc
from .slip_warning import (
    HEADS,
    OUTPUTS,
    RELEASE_HORIZONS_S,
    SLIP,
    SLIP_HORIZONS_S,
    TOUCH,
    VISION,
    WARN_HEADS,
    WARNING_FILES,
    HandEvent,
    SlipWarning,
    content_events,
    horizon_frames,
    next_event_frames,
    touch_features,
    vision_features,
    warning_values,
)

K = keys.OBSERVED_K
LONGEST = max(RELEASE_HORIZONS_S + SLIP_HORIZONS_S)


@dataclass
class WarningSamples:
    """One row per hand and observed window."""

    touch: np.ndarray
    """(N, 16) touch features."""
    vision: np.ndarray
    """(N, 16) vision features."""
    in_contact: np.ndarray
    """(N,) bool contact at K."""
    to_release: np.ndarray
    """(N,) frames from K to the hand's next let-go (inf: none in the episode)."""
    to_slip: np.ndarray
    """(N,) frames from K to its next slip (inf: none; NaN: slips not known)."""
    episode: np.ndarray
    """(N,) episode id (the cluster of the bootstrap and of the hold-out)."""
    frame: np.ndarray
    """(N,) frame index of K in the episode."""
    hand: np.ndarray
    """(N,) 0 left, 1 right."""

    def targets(self, fps: float = keys.FPS) -> np.ndarray:
        """(N, len(HEADS)) 1.0 / 0.0 event within each head's horizon, NaN when unknown."""
        cols = []
        for head in HEADS:
            kind, h = head.split("_")
            dist = self.to_slip if kind == SLIP else self.to_release
            with np.errstate(invalid="ignore"):
                cols.append(np.where(np.isnan(dist), np.nan, (dist <= horizon_frames(float(h), fps)) * 1.0))
        return np.stack(cols, 1)

    @classmethod
    def concat(cls, parts: list["WarningSamples"]) -> "WarningSamples":
        if not parts:
            raise ValueError("no windows to fit the slip warning on")
        return cls(*(np.concatenate([getattr(p, f) for p in parts]) for f in cls.__dataclass_fields__))

    def subset(self, rows: np.ndarray) -> "WarningSamples":
        return WarningSamples(*(getattr(self, f)[rows] for f in self.__dataclass_fields__))


def window_ends(num_frames: int, stride: int, future_s: float = LONGEST,
                fps: float = keys.FPS) -> np.ndarray:
    """Frames K of the windows to cut: the first full window, then every ``stride`` frames,
    while the ``future_s`` after K lies inside the episode (its labels are then known)."""
    return np.arange(K, num_frames - horizon_frames(future_s, fps) - 1, max(1, int(stride)))


def episode_samples(pressure: np.ndarray, joints: np.ndarray, joints_valid: np.ndarray,
                    events: dict[str, list[HandEvent]], episode, ends: np.ndarray) -> WarningSamples:
    """Windows ending at ``ends`` of one episode: (T, 2, 21, 21) pressure, (T, 2, 21, 3)
    joints, (T, 2) validity, and per hand its let-gos."""
    c = pressure_contact(np.asarray(pressure))
    idx = np.asarray(ends)[:, None] + np.arange(-K, 1)[None]  # (n, 13)
    parts = []
    for h, hand in enumerate(keys.HANDS):
        touch = touch_features(c.force[idx, h], c.contact_area[idx, h], c.in_contact[idx, h])
        vision = vision_features(np.asarray(joints)[idx, h], np.asarray(joints_valid)[idx, h])
        n = len(ends)
        parts.append(WarningSamples(
            touch, vision, c.in_contact[ends, h], next_event_frames(events[hand], ends, False),
            next_event_frames(events[hand], ends, True), np.full(n, episode, dtype=object),
            np.asarray(ends), np.full(n, h)))
    return WarningSamples.concat(parts)


def synthetic_content_samples(content, stride: int) -> WarningSamples | None:
    """Windows of one simulated episode (``synth.EpisodeContent``): the pressure grids and
    the detector's joints the bag would carry. Gaps are not interpolated here (filling across
    the whole episode would reach past frame K); the vision features carry the last detection
    forward, which only ever looks back."""
    from .synth import PRESENT

    T = content.plan.num_frames
    ends = window_ends(T, stride)
    if ends.size == 0:
        return None
    pressure = np.stack([content.grids[h] for h in keys.HANDS], 1)
    joints, valid = content.wilor, content.missing == PRESENT
    return episode_samples(pressure, joints, valid, content_events(content), content.plan.index, ends)


def synthetic_samples(episodes: int, seed: int, stride: int,
                      frames: tuple[int, int] | None = None) -> WarningSamples:
    """Every window of a simulated synthetic corpus (no video)."""
    from .synth import SynthConfig, plan_corpus, simulate_episode

    kw = {} if frames is None else {"frames": tuple(frames)}
    synth = SynthConfig(episodes=episodes, seed=seed, video=False, **kw)
    parts = [synthetic_content_samples(simulate_episode(p, synth), stride) for p in plan_corpus(synth)]
    return WarningSamples.concat([p for p in parts if p is not None])


# -------------------------------------------------------------------------------- fit
BOUNDS = ("episode_bootstrap", "wilson")
"""The lower bounds of held-out precision ``FitConfig.bound`` names."""


@dataclass
class FitConfig(ConfigBase):
    """How the warning is fitted."""

    hidden: int = 32
    """Units of the one hidden ReLU layer."""
    alpha: float = 1e-3
    """L2 penalty of the MLP."""
    max_iter: int = 150
    """Adam epochs."""
    holdout: int = 5
    """One episode in this many (by index) is held out for the report and the thresholds."""
    target_precision: float = 0.8
    """Precision the operating threshold must guarantee: the lowest threshold whose one-sided
    lower confidence bound (``confidence``) of the held-out episodes' precision reaches it and
    whose held-out median lead is at least ``min_lead_s`` (``operating_threshold``)."""
    confidence: float = 0.95
    """One-sided confidence of that bound. 0.5 bounds at the point precision itself, the
    earliest rule, which lands a fresh seed on either side of the target by construction."""
    bound: str = "episode_bootstrap"
    """How the precision's lower bound is taken: ``episode_bootstrap`` (the ``1 - confidence``
    quantile of the precision over held-out episodes resampled with replacement,
    ``episode_bootstrap_lower``: consecutive windows before one event, and one episode's
    events, move together) or ``wilson`` (the alarms counted as independent, which they are
    not, so its margin is too small; the rule of the seed-43 run)."""
    n_boot: int = 1000
    """Episode resamples of the ``episode_bootstrap`` bound (drawn with ``seed``)."""
    run_s: float = 180.0
    """``episode_bootstrap``: each resample is a run of this much scored episode time (s), the
    size of the run the precision must hold on (the online benchmark's: 10 episodes of 20 s,
    about 18 s of scored windows each), so the bound covers that run's sampling spread, not
    only the held-out fifth's. 0: resample as many episodes as are held out."""
    run_period_s: float = 0.5
    """``episode_bootstrap``: each resampled episode keeps the windows of one random phase of
    this period (s), as the node predicts every ``prediction_period``; 0: every window."""
    min_lead_s: float = 0.2
    """The threshold must also give a median lead of true alarms of at least this (s) there."""
    seed: int = 0
    """Seed of the MLP's initial weights."""

    def __post_init__(self):
        check_fields(self, {**at_least(self, 1, "hidden", "max_iter"), **at_least(self, 2, "holdout"),
                            **within(self, 0, 1, "target_precision", closed="neither"),
                            **within(self, 0.5, 1, "confidence", closed="left"),
                            **at_least(self, 100, "n_boot"), **at_least(self, 0, "run_s", "run_period_s"),
                            "bound": (self.bound in BOUNDS, f"must be one of {BOUNDS}"),
                            "min_lead_s": (isinstance(self.min_lead_s, (int, float)) and self.min_lead_s >= 0,
                                           "must be a number >= 0"),
                            "alpha": (self.alpha >= 0, "must be >= 0")})

    def run_shape(self) -> "RunShape":
        """The scored run the ``episode_bootstrap`` bound's resamples stand for."""
        return RunShape(self.run_s, int(round(self.run_period_s * keys.FPS)))


def heldout_rows(samples: WarningSamples, holdout: int) -> np.ndarray:
    """(N,) bool: the row's episode is held out (episode ids hashed to integers if needed)."""
    ids = np.array([e if isinstance(e, (int, np.integer)) else zlib.crc32(str(e).encode())
                    for e in samples.episode])  # crc32: stable across processes, unlike hash()
    return ids % holdout == 0


def precision_lower_bound(true_alarms: np.ndarray, alarms: np.ndarray, confidence: float) -> np.ndarray:
    """One-sided Wilson lower bound of a precision ``true_alarms / alarms`` at ``confidence``
    (0.5: the point precision). The alarms are counted as independent; consecutive windows
    before one event are not, so the bound is somewhat optimistic, never pessimistic."""
    z = NormalDist().inv_cdf(confidence)
    n = np.maximum(np.asarray(alarms, np.float64), 1.0)
    p = np.asarray(true_alarms, np.float64) / n
    centre = p + z * z / (2 * n)
    spread = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return np.clip((centre - spread) / (1 + z * z / n), 0.0, 1.0)


@dataclass
class RunShape:
    """The scored run a bootstrapped precision stands for (``episode_bootstrap_lower``)."""

    seconds: float = 0.0
    """Episode time of scored windows per resample: episodes are drawn until their time
    reaches it. 0: as many episodes as there are (the held-out set's own precision)."""
    period_frames: int = 0
    """> 0: each drawn episode keeps only the windows of one random phase of this period
    (frames), as a node predicting every ``prediction_period`` scores; 0: every window."""
    fps: float = keys.FPS
    """Frame rate, for ``seconds``."""


def _groups(clusters: np.ndarray, frames: np.ndarray | None, shape: RunShape):
    """Each row's group (its episode, and its phase when the run keeps one phase), each
    episode's groups and its seconds of scored windows."""
    _, cid = np.unique(np.asarray(clusters).astype(str), return_inverse=True)
    if frames is None:
        if shape.seconds > 0 or shape.period_frames > 0:
            raise ValueError("a run shape needs the rows' frames")
        frames = np.zeros(len(cid))
    frames = np.asarray(frames, np.int64)
    phase = frames % shape.period_frames if shape.period_frames > 0 else np.zeros_like(frames)
    keys_, gid = np.unique(np.stack([cid, phase], 1), axis=0, return_inverse=True)
    members = [np.flatnonzero(keys_[:, 0] == c) for c in range(int(cid.max()) + 1)]
    step = np.diff(np.unique(frames)).min() if len(np.unique(frames)) > 1 else 1
    secs = np.array([(np.ptp(frames[cid == c]) + step) / shape.fps for c in range(len(members))])
    return gid.reshape(-1), members, secs


def _draw(members: list, secs: np.ndarray, shape: RunShape, rng: np.random.Generator) -> np.ndarray:
    """Group weights of one resample: episodes drawn with replacement (until their time
    reaches ``shape.seconds``, or as many as there are), each with one random phase."""
    n = len(members)
    if shape.seconds > 0:
        picks = rng.integers(0, n, int(np.ceil(shape.seconds / secs.min())) + 1)
        picks = picks[: int(np.searchsorted(np.cumsum(secs[picks]), shape.seconds)) + 1]
    else:
        picks = rng.integers(0, n, n)
    groups = [m[rng.integers(0, len(m))] if shape.period_frames > 0 else m[0] for m in
              (members[c] for c in picks)]
    return np.bincount(groups, minlength=sum(len(m) for m in members)).astype(np.float64)


def episode_bootstrap_lower(labels: np.ndarray, clusters: np.ndarray, confidence: float,
                            n_boot: int = 1000, seed: int = 0, frames: np.ndarray | None = None,
                            shape: RunShape | None = None, chunk: int = 100) -> np.ndarray:
    """(N,) lower bound of the precision of the top ``i + 1`` rows (``labels`` sorted by
    score, highest first): the ``1 - confidence`` quantile of that precision over ``n_boot``
    resamples of the episodes (``clusters``: each row's) drawn with replacement, one drawn k
    times weighing k, so that one episode's correlated windows move together. ``shape``
    makes each resample a run like the one to be scored (its length, one phase of its
    prediction period; ``frames``: each row's frame). A resample with no alarm at a threshold
    counts as precision 0 there (conservative: the top few alarms rest on few episodes)."""
    shape = shape or RunShape()
    y = np.asarray(labels, np.float64)
    gid, members, secs = _groups(clusters, frames, shape)
    rng = np.random.default_rng(seed)
    prec = np.empty((n_boot, len(y)), np.float32)
    for start in range(0, n_boot, chunk):
        w = np.stack([_draw(members, secs, shape, rng) for _ in range(min(chunk, n_boot - start))])[:, gid]
        alarms = np.cumsum(w, 1)
        with np.errstate(invalid="ignore", divide="ignore"):
            prec[start:start + len(w)] = np.where(alarms > 0, np.cumsum(w * y, 1) / alarms, 0.0)
    return np.quantile(prec, 1.0 - confidence, axis=0)


def median_lead_s(event: np.ndarray, to_event_s: np.ndarray) -> float:
    """Median over the foreseen events of their lead: per event id (``event``, one per true
    alarm) its earliest alarm's time to the event, the largest ``to_event_s``. NaN: none."""
    if len(event) == 0:
        return float("nan")
    order = np.lexsort((-np.asarray(to_event_s), np.asarray(event)))
    _, first = np.unique(np.asarray(event)[order], return_index=True)
    return float(np.median(np.asarray(to_event_s)[order][first]))


def operating_threshold(scores: np.ndarray, labels: np.ndarray, target: float, confidence: float = 0.5,
                        leads: tuple[np.ndarray, np.ndarray] | None = None,
                        min_lead_s: float = 0.0, clusters: np.ndarray | None = None,
                        n_boot: int = 1000, seed: int = 0, frames: np.ndarray | None = None,
                        shape: RunShape | None = None) -> tuple[float, dict]:
    """The lowest threshold whose alarms (score >= it) have a precision whose one-sided lower
    bound at ``confidence`` is >= ``target`` and, with ``leads`` ((N,) event id and seconds to
    it of each positive row), whose median lead is >= ``min_lead_s``. The bound is the
    episode bootstrap's (``episode_bootstrap_lower``, ``n_boot`` resamples, runs shaped like
    ``shape`` with ``frames`` each row's frame) with ``clusters`` ((N,) each row's episode),
    Wilson's (``precision_lower_bound``) without. A detector that never meets both gets the threshold of its best F1
    instead (the highest precision would rest on a handful of alarms). Returns it and its
    precision, lower bound, recall, alarms, median lead and the rule that chose it."""
    order = np.argsort(-scores, kind="stable")
    s, y = scores[order], labels[order].astype(np.float64)
    tp = np.cumsum(y)
    alarms = np.arange(1, len(y) + 1)
    prec = tp / alarms
    if clusters is None:
        low, bound = precision_lower_bound(tp, alarms, confidence), "Wilson"
    else:
        low = episode_bootstrap_lower(y, np.asarray(clusters)[order], confidence, n_boot, seed,
                                      None if frames is None else np.asarray(frames)[order], shape)
        bound = "episode-bootstrap"
    rec = tp / max(y.sum(), 1.0)
    last = np.r_[s[1:] != s[:-1], True]  # a threshold covers a whole tie group

    def lead_at(i: int) -> float:
        if leads is None:
            return float("nan")
        rows = order[: i + 1][y[: i + 1] > 0]
        return median_lead_s(leads[0][rows], leads[1][rows])

    chosen, rule = None, f"lowest with precision {confidence:g} {bound} lower bound >= target"
    for i in np.flatnonzero(last & (low >= target))[::-1]:  # the lowest threshold first
        if leads is None or lead_at(int(i)) >= min_lead_s:
            chosen = int(i)
            break
    if chosen is None:
        with np.errstate(invalid="ignore", divide="ignore"):
            f1 = np.where(last, np.nan_to_num(2 * prec * rec / (prec + rec)), -1.0)
        chosen, rule = int(np.argmax(f1)), "best F1 (target precision bound or lead not reached)"
    i = chosen
    return float(s[i]), {"precision": float(prec[i]), "precision_lower": float(low[i]),
                         "recall": float(rec[i]), "alarms": int(alarms[i]),
                         "median_lead_s": lead_at(i), "rule": rule}


def heldout_leads(samples: WarningSamples, kind: str, fps: float = keys.FPS) -> tuple[np.ndarray, np.ndarray]:
    """(N,) event id and seconds from K to it of each row, for ``operating_threshold``'s
    lead (the benchmark's: an event's lead is its time minus its earliest alarm's t_K).
    An event is (episode, hand, frame); rows with no known event get id -1."""
    dist = samples.to_slip if kind == SLIP else samples.to_release
    known = np.isfinite(dist)
    key = np.array([f"{e}/{h}/{f + d:.0f}" if k else "" for e, h, f, d, k in
                    zip(samples.episode, samples.hand, samples.frame, np.nan_to_num(dist), known)])
    _, ids = np.unique(key, return_inverse=True)
    return np.where(known, ids, -1), np.where(known, dist / fps, np.nan)


def fit_warning(samples: WarningSamples, inputs: str, config: FitConfig | None = None) -> SlipWarning:
    """The detector (``inputs``: touch or vision) fitted on the non-held-out windows."""
    from sklearn.neural_network import MLPClassifier

    config = config or FitConfig()
    y = samples.targets()
    if np.isnan(y).any():
        raise ValueError("the slip warning needs known slips for every window (a synthetic corpus)")
    held = heldout_rows(samples, config.holdout)
    if held.all() or not held.any():
        raise ValueError(f"need episodes both fitted and held out (holdout={config.holdout})")
    x = (samples.vision if inputs == VISION else np.concatenate([samples.touch, samples.vision], 1))
    mean, scale = x[~held].mean(0), x[~held].std(0)
    scale = np.where(scale > 1e-9, scale, 1.0)
    net = MLPClassifier(hidden_layer_sizes=(config.hidden,), alpha=config.alpha,
                        max_iter=config.max_iter, random_state=config.seed,
                        early_stopping=True, n_iter_no_change=10)
    net.fit((x[~held] - mean) / scale, y[~held].astype(int))
    model = SlipWarning(inputs, mean, scale, list(net.coefs_), list(net.intercepts_))
    proba = model.head_proba(x[held])
    warn = warning_values(proba)
    ones = np.ones((1, int(held.sum())))
    auc = {head: float(weighted_auc(proba[:, i], y[held, i], ones)[0]) for i, head in enumerate(HEADS)}
    thresholds, at = {}, {}
    held_samples = samples.subset(held)
    for i, (name, head) in enumerate(zip(OUTPUTS[:4], WARN_HEADS)):
        thresholds[name], at[name] = operating_threshold(
            warn[:, i], y[held, HEADS.index(head)], config.target_precision, config.confidence,
            heldout_leads(held_samples, head.split("_")[0]), config.min_lead_s,
            held_samples.episode if config.bound == "episode_bootstrap" else None, config.n_boot, config.seed,
            held_samples.frame, config.run_shape())
    model.thresholds = thresholds
    model.metrics = {"n_windows": int(len(y)), "n_fitted": int((~held).sum()), "n_heldout": int(held.sum()),
                     "n_episodes": int(len(set(samples.episode.tolist()))),
                     "positive_rate": {h: float(y[:, i].mean()) for i, h in enumerate(HEADS)},
                     "heldout_auc": auc, "heldout_at_threshold": at,
                     "target_precision": config.target_precision, "confidence": config.confidence,
                     "min_lead_s": config.min_lead_s, "bound": config.bound, "config": config.to_dict(),
                     "epochs": int(net.n_iter_)}
    return model


def fit_checkpoint(samples: WarningSamples, out: str | Path, config: FitConfig | None = None,
                   provenance: dict | None = None) -> dict[str, Path]:
    """Fit the touch detector and its vision-only twin and write both into ``out``."""
    paths = {}
    for inputs in (TOUCH, VISION):
        model = fit_warning(samples, inputs, config)
        model.metrics["corpus"] = dict(provenance or {})
        paths[inputs] = model.save(Path(out) / WARNING_FILES[inputs])
    return paths


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=300, help="synthetic episodes simulated")
    parser.add_argument("--seed", type=int, default=0, help="corpus seed (the default checkpoint's: 0)")
    parser.add_argument("--stride", type=int, default=3, help="frames between window ends")
    parser.add_argument("--hidden", type=int, default=FitConfig.hidden)
    parser.add_argument("--bound", choices=BOUNDS, default=FitConfig.bound,
                        help="lower bound of held-out precision the thresholds must hold (FitConfig.bound)")
    parser.add_argument("--out", type=Path, required=True, help="checkpoint folder to write into")
    args = parser.parse_args(argv)
    samples = synthetic_samples(args.episodes, args.seed, args.stride)
    config = FitConfig(hidden=args.hidden, bound=args.bound)
    paths = fit_checkpoint(samples, args.out, config,
                           {"synthetic_episodes": args.episodes, "seed": args.seed, "stride": args.stride})
    for inputs, path in paths.items():
        m = SlipWarning.load(path).metrics
        aucs = ", ".join(f"{h} {m['heldout_auc'][h]:.3f}" for h in WARN_HEADS)
        print(f"{inputs}: {m['n_windows']} windows of {m['n_episodes']} episodes; held-out AUC {aucs}; "
              f"wrote {path}")
        for name, at in m["heldout_at_threshold"].items():
            print(f"  {name}: threshold {SlipWarning.load(path).thresholds[name]:.3f}, held-out precision "
                  f"{at['precision']:.3f} (lower bound {at['precision_lower']:.3f}, {at['alarms']} alarms), "
                  f"recall {at['recall']:.3f}, median lead {at['median_lead_s']:.2f} s; {at['rule']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Touch oracle: how much of a hand's future motion can touch explain that vision cannot?

This gates every DTWM-vs-control experiment on the synthetic world (issue #10): if a strong
non-linear regressor given exact vision features gains little from the force, no world model
can show that touch helps. For every hand and clip window of a synthetic corpus (the clip
cache's starts, ``dtwm_data.clips.plan_clips``, observation ending at K = 12), gradient boosting
(sklearn ``HistGradientBoosting*``), cross-validated with episodes as groups, predicts

- the hand's displacement from frame K to K+12, K+24 and K+36 (centroid of its 21 projected
  joints, pixels at 640x480), and
- for a hand holding an object at K, whether it lets go within the 36 predicted frames
  (and within chunk 1, frames 13-28),

from (a) generous *vision* features, which no video model could beat: the exact hand track
over frames 0..12, finger closure, the true phase of every observed frame, the time since the
hand's last reach, contact and release, and for a reaching hand where it will touch; and from
(b) the same plus *touch* features from the stored pressure grids: force and contact series,
the paper's observed trend, log-ratios of the force. Every figure is printed against its
baseline with a 95% interval from a cluster bootstrap over episodes.

    .venv/bin/python -m benchmarks.touch_oracle --episodes 600 --seed 11 \\
        --out docs/results/touch_oracle/seed11.json

Targets (issue #10, on a seed the world was not tuned on): touch cuts the vision-only
displacement error by >= 25%; release AUC <= 0.6 from vision, >= 0.8 with touch.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dtwm_data import keys
from dtwm_data.clips import plan_clips
from dtwm_data.config_base import at_least, check_fields, within
from dtwm_data.contact_stats import (ContactSeries, EpisodeResampling, episode_bootstrap_weights,
                                     observed_trend, weighted_auc)
from dtwm_data.skeleton import Pinhole
from dtwm_data.synth import EpisodeContent, SynthConfig, plan_corpus, simulate_episode
from dtwm_data.synth_events import HOLD, REACH

K = keys.OBSERVED_K
HORIZONS = (12, 24, 36)  # frames after K
CHUNK1 = (13, 28)  # frames of the clip (inclusive): the first predicted chunk
TREND_CLIP = 3.0
SUBSETS = ("all", "holding")  # every hand-window; hands holding an object at K


@dataclass
class OracleConfig(EpisodeResampling):
    """What the oracle is run on and how hard it tries (folds and bootstrap draws: the fields of
    :class:`~dtwm_data.contact_stats.EpisodeResampling`)."""

    episodes: int = 600
    """Synthetic episodes simulated (no video is rendered: the oracle reads the world's state)."""
    seed: int = 11
    """Corpus seed. Report a seed the world's parameters were not tuned on."""
    frames: tuple[int, int] = SynthConfig.frames
    """Episode length range, frames (the corpus default)."""
    max_iter: int = 100
    """Boosting iterations of every regressor and classifier."""
    learning_rate: float = 0.08
    """Boosting learning rate."""
    max_leaf_nodes: int = 31
    """Leaves per boosted tree."""

    def __post_init__(self):
        self.frames = tuple(self.frames)
        check_fields(self, {
            **self.resampling_rules(min_boot=100),
            "episodes": (self.episodes >= 2 * self.n_splits, f"must be >= 2 * n_splits = {2 * self.n_splits}"),
            **at_least(self, 1, "max_iter"), **within(self, 0, 1, "learning_rate", closed="right"),
            **at_least(self, 2, "max_leaf_nodes")})


@dataclass
class HandWindows:
    """One row per hand and clip window."""

    vision: np.ndarray
    """(N, Fv) vision features."""
    touch: np.ndarray
    """(N, Ft) touch features (used together with ``vision``)."""
    displacement: np.ndarray
    """(N, len(HORIZONS), 2) hand displacement from frame K, pixels (x, y)."""
    holding: np.ndarray
    """(N,) bool, the hand holds an object at frame K."""
    release: np.ndarray
    """(N,) bool, the hand lets go within the 36 predicted frames."""
    release_chunk1: np.ndarray
    """(N,) bool, ... within chunk 1."""
    episode: np.ndarray
    """(N,) int episode index (the bootstrap and CV group)."""


# ------------------------------------------------------------------------------ features
def _since(events: list[int], frames: np.ndarray) -> np.ndarray:
    """Frames since the latest event at or before each frame (NaN when none yet)."""
    ev = np.sort(np.asarray(events, np.float64))
    if ev.size == 0:
        return np.full(frames.shape, np.nan)
    idx = np.searchsorted(ev, frames, side="right") - 1
    return np.where(idx >= 0, frames - ev[np.maximum(idx, 0)], np.nan)


def _vision(content: EpisodeContent, hand: str, centroid: np.ndarray,
            starts: list[int]) -> np.ndarray:
    """(n, Fv) vision features of one hand's windows."""
    ev = content.events[hand]
    T = centroid.shape[0]
    k = np.asarray(starts) + K
    obs = k[:, None] + np.arange(-K, 1)[None]  # (n, 13) observed frames
    track = centroid[obs] - centroid[k][:, None]  # (n, 13, 2), 0 at K
    cyc = ev.cycles
    since = np.stack([_since([c.reach_start for c in cyc], k),
                      _since([c.contact for c in cyc], k),
                      _since([c.release for c in cyc if c.release is not None], k)], -1)
    target = np.full((len(k), 2), np.nan)  # where a reaching hand will touch
    for i, t in enumerate(k):
        c = ev.cycle[t]
        if ev.phase[t] == REACH and cyc[c].contact < T:
            target[i] = centroid[cyc[c].contact] - centroid[t]
    return np.concatenate([
        track[:, :-1].reshape(len(k), -1), centroid[k], ev.closure[obs].mean(-1),
        ev.closure[k], ev.phase[obs].astype(np.float64), since, target, k[:, None]], 1)


def _touch(series: ContactSeries, h: int) -> np.ndarray:
    """(n, Ft) touch features of one hand's windows (observed frames 0..K only)."""
    f = series.force[:, :K + 1, h]  # (n, 13)
    trend = np.clip(np.nan_to_num(observed_trend(series.force[:, :K + 1])[:, h]),
                    -TREND_CLIP, TREND_CLIP)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = [np.where((f[:, K] > 0) & (f[:, j] > 0), np.log(f[:, K] / f[:, j]), np.nan)
                 for j in (0, 4, 8, 10)]
    return np.concatenate([
        f, series.in_contact[:, :K + 1, h].astype(np.float64), series.area[:, K:K + 1, h],
        np.stack([trend, np.abs(trend), *ratio], -1)], 1)


def episode_windows(content: EpisodeContent, index: int, cam: Pinhole) -> HandWindows | None:
    """The hand-windows of one simulated episode (None when it is shorter than a clip)."""
    T = content.plan.num_frames
    starts = plan_clips(T)
    if not starts:
        return None
    centroid = cam.project(content.joints).mean(axis=-2)  # (T, 2, 2) px
    pressure = np.stack([content.grids[h] for h in keys.HANDS], axis=1)  # (T, 2, 21, 21)
    # as the clip cache stores it: float16, off-hand cells 0
    pressure = np.nan_to_num(pressure).astype(np.float16).astype(np.float32)
    clips = np.stack([pressure[s:s + keys.CLIP_FRAMES] for s in starts])
    series = ContactSeries.from_pressure(clips, [str(index)] * len(starts))
    k = np.asarray(starts) + K
    parts = []
    for h, hand in enumerate(keys.HANDS):
        ev = content.events[hand]
        rel = np.array([c.release for c in ev.cycles if c.release is not None], np.int64)
        after = rel[None, :] - k[:, None]  # (n, R) frames after K
        parts.append(HandWindows(
            vision=_vision(content, hand, centroid[:, h], starts),
            touch=_touch(series, h),
            displacement=np.stack([centroid[k + d, h] - centroid[k, h] for d in HORIZONS], 1),
            holding=ev.phase[k] == HOLD,
            release=(ev.phase[k] == HOLD) & ((after >= 1) & (after <= 36)).any(1),
            release_chunk1=(ev.phase[k] == HOLD) & ((after >= CHUNK1[0] - K)
                                                    & (after <= CHUNK1[1] - K)).any(1),
            episode=np.full(len(starts), index)))
    return concat(parts)


def concat(parts: list[HandWindows]) -> HandWindows:
    """The rows of ``parts``, in order."""
    return HandWindows(*(np.concatenate([getattr(p, f) for p in parts])
                         for f in HandWindows.__dataclass_fields__))


def collect(config: OracleConfig) -> HandWindows:
    """Simulate the corpus (events, force, joints; no video) and cut its hand-windows."""
    synth = SynthConfig(episodes=config.episodes, seed=config.seed, frames=config.frames,
                        video=False)
    cam = Pinhole.wilor_default()
    parts = [episode_windows(simulate_episode(plan, synth), plan.index, cam)
             for plan in plan_corpus(synth)]
    return concat([p for p in parts if p is not None])


# ----------------------------------------------------------------------------- models
def _folds(x: np.ndarray, groups: np.ndarray, n_splits: int):
    """(train, test, columns) per GroupKFold fold; a column with no value in the training part
    (e.g. the reach target among holding hands) is left out, as the binner cannot bin it."""
    from sklearn.model_selection import GroupKFold

    for train, test in GroupKFold(n_splits=n_splits).split(groups, groups, groups):
        yield train, test, np.isfinite(x[train]).any(0)


def _booster(config: OracleConfig) -> dict:
    return dict(max_iter=config.max_iter, learning_rate=config.learning_rate,
                max_leaf_nodes=config.max_leaf_nodes, early_stopping=False,
                l2_regularization=1.0, random_state=0)


def oof_displacement(x: np.ndarray, y: np.ndarray, groups: np.ndarray,
                     config: OracleConfig) -> np.ndarray:
    """Out-of-fold predictions (N, H, 2) of the displacement, one booster per output."""
    from sklearn.ensemble import HistGradientBoostingRegressor

    flat = y.reshape(len(y), -1)
    out = np.empty_like(flat)
    for train, test, cols in _folds(x, groups, config.n_splits):
        xs = x[:, cols]
        for j in range(flat.shape[1]):
            model = HistGradientBoostingRegressor(**_booster(config))
            out[test, j] = model.fit(xs[train], flat[train, j]).predict(xs[test])
    return out.reshape(y.shape)


def oof_release(x: np.ndarray, y: np.ndarray, groups: np.ndarray,
                config: OracleConfig) -> np.ndarray:
    """Out-of-fold release probabilities (N,); a one-class training fold predicts its rate."""
    from sklearn.ensemble import HistGradientBoostingClassifier

    out = np.empty(len(y))
    for train, test, cols in _folds(x, groups, config.n_splits):
        if y[train].all() or not y[train].any():
            out[test] = float(y[train].mean())
            continue
        model = HistGradientBoostingClassifier(**_booster(config))
        xs = x[:, cols]
        out[test] = model.fit(xs[train], y[train]).predict_proba(xs[test])[:, 1]
    return out


# ------------------------------------------------------------------------- statistics
def _interval(draws: np.ndarray) -> list[float]:
    return [float(np.nanquantile(draws, 0.025)), float(np.nanquantile(draws, 0.975))]


def error_gain(base: np.ndarray, new: np.ndarray, groups: np.ndarray, n_boot: int,
               rng: np.random.Generator) -> dict:
    """Mean squared errors of two predictors on the same rows and the share of ``base``'s error
    that ``new`` removes, 1 - mean(new) / mean(base), with cluster-bootstrap intervals."""
    gain = []
    for w in episode_bootstrap_weights(groups, n_boot, rng):
        gain.append(1.0 - (w @ new) / (w @ base))
    return {"base": float(base.mean()), "new": float(new.mean()),
            "gain": float(1.0 - new.mean() / base.mean()),
            "gain_ci": _interval(np.concatenate(gain))}


def auc_pair(vision: np.ndarray, both: np.ndarray, y: np.ndarray, groups: np.ndarray,
             n_boot: int, rng: np.random.Generator) -> dict:
    """AUC from vision and from vision + touch, and their difference, with intervals."""
    out = {"n": int(y.size), "rate": float(y.mean())}
    if y.all() or not y.any():
        return {**out, "vision": float("nan"), "touch": float("nan")}
    ones = np.ones((1, y.size))
    out["vision"] = float(weighted_auc(vision, y, ones)[0])
    out["touch"] = float(weighted_auc(both, y, ones)[0])
    av, at = [], []
    for w in episode_bootstrap_weights(groups, n_boot, rng):
        av.append(weighted_auc(vision, y, w))
        at.append(weighted_auc(both, y, w))
    av, at = np.concatenate(av), np.concatenate(at)
    out |= {"vision_ci": _interval(av), "touch_ci": _interval(at),
            "gain": out["touch"] - out["vision"], "gain_ci": _interval(at - av)}
    return out


def _sq(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    return ((pred - truth) ** 2).sum(-1)  # (N, H) squared px error


def _displacement_figures(w: HandWindows, pv: np.ndarray, pt: np.ndarray, sel: np.ndarray,
                          config: OracleConfig, rng) -> dict:
    g = w.episode[sel]
    copy = _sq(np.zeros_like(w.displacement[sel]), w.displacement[sel])
    ev, et = _sq(pv[sel], w.displacement[sel]), _sq(pt[sel], w.displacement[sel])
    out = {"n": int(sel.sum()), "horizons": {}}
    for i, d in enumerate(HORIZONS):
        out["horizons"][str(d)] = error_gain(ev[:, i], et[:, i], g, config.n_boot, rng)
    out["mean"] = error_gain(ev.mean(1), et.mean(1), g, config.n_boot, rng)
    out["vision_vs_copy"] = error_gain(copy.mean(1), ev.mean(1), g, config.n_boot, rng)
    return out


def evaluate(w: HandWindows, config: OracleConfig) -> dict:
    """Every figure of the oracle on the hand-windows ``w``."""
    rng = np.random.default_rng([config.seed, 0x0AC1E])
    both = np.concatenate([w.vision, w.touch], 1)
    pv = oof_displacement(w.vision, w.displacement, w.episode, config)
    pt = oof_displacement(both, w.displacement, w.episode, config)
    disp = {s: _displacement_figures(w, pv, pt, w.holding | (s == "all"), config, rng)
            for s in SUBSETS}
    hold = w.holding
    rel = {}
    for name, y in (("36_frames", w.release), ("chunk1", w.release_chunk1)):
        y = y[hold]
        pv_r = oof_release(w.vision[hold], y, w.episode[hold], config)
        pt_r = oof_release(both[hold], y, w.episode[hold], config)
        rel[name] = auc_pair(pv_r, pt_r, y, w.episode[hold], config.n_boot, rng)
    return {"displacement": disp, "release_auc": rel,
            "n_hand_windows": int(len(w.holding)), "n_episodes": int(len(set(w.episode))),
            "n_features": {"vision": int(w.vision.shape[1]), "touch": int(w.touch.shape[1])}}


# ------------------------------------------------------------------------------ report
def _ci(v: float, ci: list[float], fmt: str) -> str:
    return f"{v:{fmt}} [{ci[0]:{fmt}}, {ci[1]:{fmt}}]"


def report(result: dict) -> str:
    """Markdown tables of the oracle's figures."""
    lines = ["| hand-windows | horizon | n | copy-last (px²) | vision (px²) | vision+touch (px²)"
             " | touch cuts vision's error by [95% CI] |", "|---|---|---|---|---|---|---|"]
    for s in SUBSETS:
        d = result["displacement"][s]
        rows = [(f"+{h}", d["horizons"][h]) for h in d["horizons"]] + [("mean", d["mean"])]
        copy = d["vision_vs_copy"]["base"]
        for name, r in rows:
            c = f"{copy:.0f}" if name == "mean" else ""
            lines.append(f"| {s} | {name} | {d['n']} | {c} | {r['base']:.0f} | {r['new']:.0f} | "
                         f"{_ci(100 * r['gain'], [100 * v for v in r['gain_ci']], '.1f')} % |")
    lines += ["", "| release of a hand holding at K | n | base rate | AUC vision [95% CI] | "
              "AUC vision+touch [95% CI] | gain [95% CI] |", "|---|---|---|---|---|---|"]
    for name, r in result["release_auc"].items():
        if "vision_ci" not in r:
            lines.append(f"| {name} | {r['n']} | {r['rate']:.3f} | n/a | n/a | n/a |")
            continue
        lines.append(f"| within {name.replace('_', ' ')} | {r['n']} | {r['rate']:.3f} | "
                     f"{_ci(r['vision'], r['vision_ci'], '.3f')} | "
                     f"{_ci(r['touch'], r['touch_ci'], '.3f')} | "
                     f"{_ci(r['gain'], r['gain_ci'], '+.3f')} |")
    return "\n".join(lines)


def targets(result: dict) -> dict[str, bool]:
    """The issue's acceptance targets, each True when met (point estimates)."""
    rel = result["release_auc"]["36_frames"]
    return {"touch cuts the vision error by >= 25% (all hand-windows, mean over horizons)":
            result["displacement"]["all"]["mean"]["gain"] >= 0.25,
            "release AUC from vision <= 0.6": rel["vision"] <= 0.6,
            "release AUC with touch >= 0.8": rel["touch"] >= 0.8}


def run(config: OracleConfig) -> dict:
    t0 = time.perf_counter()
    windows = collect(config)
    t1 = time.perf_counter()
    result = evaluate(windows, config)
    result["config"] = config.to_dict()
    result["seconds"] = {"simulate": round(t1 - t0, 1),
                         "fit_and_bootstrap": round(time.perf_counter() - t1, 1)}
    result["targets"] = targets(result)
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    d = OracleConfig()
    parser.add_argument("--episodes", type=int, default=d.episodes)
    parser.add_argument("--seed", type=int, default=d.seed)
    parser.add_argument("--n-boot", type=int, default=d.n_boot)
    parser.add_argument("--max-iter", type=int, default=d.max_iter)
    parser.add_argument("--out", type=Path, help="write the figures as JSON here")
    args = parser.parse_args(argv)
    config = OracleConfig(episodes=args.episodes, seed=args.seed, n_boot=args.n_boot,
                          max_iter=args.max_iter)
    result = run(config)
    print(f"touch oracle, seed {config.seed}: {result['n_episodes']} episodes, "
          f"{result['n_hand_windows']} hand-windows ({result['seconds']})")
    print(report(result))
    for name, ok in result["targets"].items():
        print(f"  target {'met' if ok else 'NOT met'}: {name}")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=1) + "\n")
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

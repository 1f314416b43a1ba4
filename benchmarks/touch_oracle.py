"""Touch oracle: how much of a hand's future motion can touch explain that vision cannot, at
the windows the node meets (issue #25)?

This gates every DTWM-vs-control experiment on the synthetic world: if a strong non-linear
regressor given everything the frames show gains little from the force, no world model can show
that touch helps. For every hand and every window ending at K = 12, 12 + stride, ... of a
synthetic episode (K runs over the whole episode, not only the clip cache's starts; observation
frames K-12..K, as the node's window), gradient boosting (sklearn ``HistGradientBoosting*``),
cross-validated with episodes as groups, predicts

- the hand's displacement from frame K to K+12, K+24 and K+36 (centroid of its 21 projected
  joints, pixels at 640x480), scored by the mean Euclidean error (squared error beside it), and
- for a hand holding an object at K, whether it lets go within the next 16 frames (and 36),

from (a) *vision*: only what the frames show — the exact hand track of the observed frames and
its velocity, the image position at K, finger closure, whether the hand holds an object in each
observed frame (visible: the object moves with the hand), where this hand's objects lie relative
to it at K, which hand. No phase, no reach target, no time since an unseen event, no hidden
state; and from (b) the same plus *touch* from the stored pressure grids (float16, as the clip
cache keeps them): force, contact area and in-contact per observed frame, the paper's observed
trend, log-ratios of the force. Every figure is printed against its baseline with a 95% interval
from a cluster bootstrap over episodes.

    OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.touch_oracle --episodes 300 --seed 21 --n-boot 1000 \\
        --out docs/results/touch_oracle/seed21_fresh.json

Targets (issue #25, on a seed the world was not tuned on): touch cuts the vision-only mean
Euclidean displacement error by >= 20%; release AUC (within 16 frames) <= 0.65 from vision,
>= 0.9 with touch.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dtwm_data import keys
from dtwm_data.channels import pressure_contact
from dtwm_data.config_base import at_least, check_fields, within
from dtwm_data.contact_stats import EpisodeResampling, episode_bootstrap_weights, observed_trend, weighted_auc
from dtwm_data.skeleton import Pinhole
from dtwm_data.synth import EpisodeContent, SynthConfig, plan_corpus, simulate_episode
from dtwm_data.synth_events import HOLD

K = keys.OBSERVED_K
HORIZONS = (12, 24, 36)  # frames after K
RELEASE_WITHIN = {"16_frames": 16, "36_frames": 36}  # the first is the target
TREND_CLIP = 3.0
SUBSETS = ("all", "holding")  # every hand-window; hands holding an object at K


@dataclass
class OracleConfig(EpisodeResampling):
    """What the oracle is run on and how hard it tries (folds and bootstrap draws: the fields of
    :class:`~dtwm_data.contact_stats.EpisodeResampling`)."""

    episodes: int = 600
    """Synthetic episodes simulated (no video is rendered: the oracle reads the world's state)."""
    seed: int = 21
    """Corpus seed. Report a seed the world's parameters were not tuned on."""
    frames: tuple[int, int] = SynthConfig.frames
    """Episode length range, frames (the corpus default)."""
    stride: int = 6
    """Frames between the ends K of consecutive windows of an episode (any K, not clip starts)."""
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
            **at_least(self, 1, "max_iter", "stride"),
            **within(self, 0, 1, "learning_rate", closed="right"),
            **at_least(self, 2, "max_leaf_nodes")})


@dataclass
class HandWindows:
    """One row per hand and window end K."""

    vision: np.ndarray
    """(N, Fv) vision features."""
    touch: np.ndarray
    """(N, Ft) touch features (used together with ``vision``)."""
    displacement: np.ndarray
    """(N, len(HORIZONS), 2) hand displacement from frame K, pixels (x, y)."""
    holding: np.ndarray
    """(N,) bool, the hand holds an object at frame K."""
    release: np.ndarray
    """(N, len(RELEASE_WITHIN)) bool, a hand holding at K lets go within 16 (36) frames."""
    episode: np.ndarray
    """(N,) int episode index (the bootstrap and CV group)."""


# ------------------------------------------------------------------------------ features
def window_ends(num_frames: int, stride: int) -> np.ndarray:
    """Ends K of the windows of an episode: every ``stride``-th frame from 12 on, leaving the
    36 frames of the longest horizon inside the episode."""
    return np.arange(K, num_frames - HORIZONS[-1], stride)


def _objects_near(content: EpisodeContent, hand: str, centre: np.ndarray,
                  k: np.ndarray) -> np.ndarray:
    """(n, 4) where this hand's (up to two) objects lie at K relative to the hand, nearest
    first (NaN for a missing second object): visible in the frame."""
    mine = [o for o in content.objects if o.hand == hand]
    rel = np.stack([o.pos[k] + content.sway[k] - centre for o in mine], 1)  # (n, m, 2)
    order = np.argsort(np.hypot(rel[..., 0], rel[..., 1]), axis=1)
    rel = np.take_along_axis(rel, order[..., None], 1)
    out = np.full((len(k), 2, 2), np.nan)
    out[:, :rel.shape[1]] = rel[:, :2]
    return out.reshape(len(k), 4)


def _vision(content: EpisodeContent, h: int, hand: str, centroid: np.ndarray,
            k: np.ndarray) -> np.ndarray:
    """(n, Fv) what the frames of the windows ending at ``k`` show of one hand."""
    ev = content.events[hand]
    obs = k[:, None] + np.arange(-K, 1)[None]  # (n, 13) observed frames
    track = centroid[obs] - centroid[k][:, None]  # (n, 13, 2), 0 at K
    held = np.zeros(content.plan.num_frames, bool)
    for o in content.objects:
        if o.hand == hand:
            held |= o.held
    return np.concatenate([
        track[:, :-1].reshape(len(k), -1), centroid[k],
        centroid[k] - centroid[k - 1], (centroid[k] - centroid[k - 4]) / 4.0,
        ev.closure[obs].mean(-1), ev.closure[k], held[obs].astype(np.float64),
        _objects_near(content, hand, centroid[k], k), np.full((len(k), 1), float(h))], 1)


def _touch(force: np.ndarray, area: np.ndarray, contact: np.ndarray, k: np.ndarray) -> np.ndarray:
    """(n, Ft) touch features of one hand's windows (observed frames K-12..K only)."""
    obs = k[:, None] + np.arange(-K, 1)[None]
    f = force[obs]  # (n, 13)
    trend = observed_trend(np.stack([f, f], -1))[:, 0]
    trend = np.clip(np.nan_to_num(trend), -TREND_CLIP, TREND_CLIP)
    with np.errstate(divide="ignore", invalid="ignore"):
        logf = np.where(f > 0, np.log(np.maximum(f, 1e-12)), np.nan)
    ratio = [logf[:, K] - logf[:, j] for j in (0, 4, 8, 10)]
    bend = logf[:, K] - 2 * logf[:, K // 2] + logf[:, 0]  # curvature: how far a course has run
    return np.concatenate([f, contact[obs].astype(np.float64), area[k][:, None],
                           np.stack([trend, np.abs(trend), *ratio, bend], -1)], 1)


def episode_windows(content: EpisodeContent, index: int, cam: Pinhole,
                    stride: int) -> HandWindows | None:
    """The hand-windows of one simulated episode (None when it is too short for one)."""
    k = window_ends(content.plan.num_frames, stride)
    if not k.size:
        return None
    centroid = cam.project(content.joints).mean(axis=-2)  # (T, 2, 2) px
    pressure = np.stack([content.grids[h] for h in keys.HANDS], axis=1)  # (T, 2, 21, 21)
    # as the clip cache stores it: float16, off-hand cells 0
    pressure = np.nan_to_num(pressure).astype(np.float16).astype(np.float32)
    c = pressure_contact(pressure)  # force (T, 2) ...
    parts = []
    for h, hand in enumerate(keys.HANDS):
        ev = content.events[hand]
        rel = np.array([cy.release for cy in ev.cycles if cy.release is not None], np.int64)
        after = rel[None, :] - k[:, None]  # (n, R) frames after K
        holding = ev.phase[k] == HOLD
        release = np.stack([holding & ((after >= 1) & (after <= n)).any(1)
                            for n in RELEASE_WITHIN.values()], 1)
        parts.append(HandWindows(
            vision=_vision(content, h, hand, centroid[:, h], k),
            touch=_touch(c.force[:, h], c.contact_area[:, h], c.in_contact[:, h], k),
            displacement=np.stack([centroid[k + d, h] - centroid[k, h] for d in HORIZONS], 1),
            holding=holding, release=release, episode=np.full(len(k), index)))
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
    parts = [episode_windows(simulate_episode(plan, synth), plan.index, cam, config.stride)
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
    """Out-of-fold predictions (N, H, 2) of the displacement, one booster per output (squared
    loss: an absolute-error loss, tried on the tuning seed, predicted the median 'no move' for
    both and lowered vision and touch alike)."""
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
    """Mean errors of two predictors on the same rows and the share of ``base``'s error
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


def _euclid(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    return np.sqrt(((pred - truth) ** 2).sum(-1))  # (N, H) px


def _displacement_figures(w: HandWindows, pv: np.ndarray, pt: np.ndarray, sel: np.ndarray,
                          config: OracleConfig, rng) -> dict:
    """Per horizon and averaged over them: mean Euclidean error (the primary figure) and,
    beside it, mean squared error, of vision vs vision + touch, and vision vs copy-last."""
    g, truth = w.episode[sel], w.displacement[sel]
    out = {"n": int(sel.sum())}
    for name, power in (("euclidean", 1), ("squared", 2)):
        copy = _euclid(np.zeros_like(truth), truth) ** power
        ev, et = _euclid(pv[sel], truth) ** power, _euclid(pt[sel], truth) ** power
        fig = {"horizons": {str(d): error_gain(ev[:, i], et[:, i], g, config.n_boot, rng)
                            for i, d in enumerate(HORIZONS)},
               "mean": error_gain(ev.mean(1), et.mean(1), g, config.n_boot, rng),
               "vision_vs_copy": error_gain(copy.mean(1), ev.mean(1), g, config.n_boot, rng)}
        out[name] = fig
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
    for i, name in enumerate(RELEASE_WITHIN):
        y = w.release[hold, i]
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
    lines = ["| hand-windows | horizon | n | copy-last | vision | vision+touch | touch cuts "
             "vision's error by [95% CI] | same, squared error |",
             "|---|---|---|---|---|---|---|---|"]
    for s in SUBSETS:
        d = result["displacement"][s]
        eu, sq = d["euclidean"], d["squared"]
        names = list(eu["horizons"]) + ["mean"]
        for name in names:
            r = eu["mean"] if name == "mean" else eu["horizons"][name]
            q = sq["mean"] if name == "mean" else sq["horizons"][name]
            c = f"{eu['vision_vs_copy']['base']:.1f} px" if name == "mean" else ""
            label = "mean" if name == "mean" else f"+{name}"
            lines.append(
                f"| {s} | {label} | {d['n']} | {c} | {r['base']:.1f} px | {r['new']:.1f} px | "
                f"{_ci(100 * r['gain'], [100 * v for v in r['gain_ci']], '.1f')} % | "
                f"{_ci(100 * q['gain'], [100 * v for v in q['gain_ci']], '.1f')} % |")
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
    rel = result["release_auc"]["16_frames"]
    gain = result["displacement"]["all"]["euclidean"]["mean"]["gain"]
    return {"touch cuts the vision mean Euclidean error by >= 20% (all hand-windows, mean over "
            "horizons)": gain >= 0.20,
            "release AUC (16 frames) from vision <= 0.65": rel["vision"] <= 0.65,
            "release AUC (16 frames) with touch >= 0.9": rel["touch"] >= 0.9}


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
    parser.add_argument("--stride", type=int, default=d.stride)
    parser.add_argument("--out", type=Path, help="write the figures as JSON here")
    args = parser.parse_args(argv)
    config = OracleConfig(episodes=args.episodes, seed=args.seed, n_boot=args.n_boot,
                          max_iter=args.max_iter, stride=args.stride)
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

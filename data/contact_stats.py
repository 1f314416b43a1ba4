"""Contact and force dynamics of a corpus (paper, appendix "Contact and force dynamics of the
corpus", table "tab:force") and the release predictor the ROS node's diagnostics use.

Definitions (all on the pressure taxels of a hand, flexion excluded; ``channels.pressure_contact``):

- a taxel is pressed above 0.05; a hand is *in contact* when more than 2% of its taxels are pressed;
  the *force* is the sum of its taxel values; the centre of pressure (CoP) is in grid cells;
- evaluation layout: the observation ends at frame 12; chunk 1 = frames 13-28, chunk 2 = 29-44;
- *observed trend* = (mean force of frames 9-12 - mean force of frames 0-3) / force at frame 12;
- a hand is *released* within a chunk when it is in contact at frame 12 and out of contact at some
  frame of the chunk.

Table rows. "Changes" means at some frame of the chunk, relative to frame 12, like the release:

- contact state of the two hands taken together (in contact = either hand is) changes: over clips;
- contact state of a hand changes: over hands;
- force of a hand in contact (at frame 12) changes by > 20% / > 50% of its frame-12 force;
- CoP of a hand in contact moves > 2 cells (frames without pressure have no CoP and are skipped);
- release rate of the hands in contact at frame 12, by tercile of the observed trend (decaying =
  lowest third, steady = middle, rising = highest), and the decaying/rising vs steady ratios within
  each fifth of the current force;
- AUC of a logistic release predictor on (force, contact area), then with the trend added,
  out-of-fold over ``GroupKFold`` with episodes as groups, with a bootstrap-over-episodes 95%
  interval of each AUC and of the gain.

The trend enters the logistic model as its value *and its magnitude*: the corpus effect is
U-shaped (a decaying and a rising force both signal a release), which a term linear in the trend
alone cannot express. The trend is clipped to +-``trend_clip`` because dividing by a small
frame-12 force produces rare huge values that would dominate a linear model.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

import numpy as np

from . import keys
from .channels import pressure_contact
from .config_base import ConfigBase, Rules, above, at_least, check_fields, within
from .jsondoc import FormatDocument

LAST_OBS = keys.OBSERVED_K  # 12
CHUNK_FRAMES = keys.CHUNK_LATENTS * keys.TEMPORAL_GROUP  # 16
# chunk -> [start, stop) pixel frames: 13-28 and 29-44
CHUNKS = {c: (LAST_OBS + 1 + (c - 1) * CHUNK_FRAMES, LAST_OBS + 1 + c * CHUNK_FRAMES) for c in (1, 2)}
TREND_EARLY = (0, 4)  # frames 0-3
TREND_LATE = (LAST_OBS - 3, LAST_OBS + 1)  # frames 9-12
FORCE_CHANGE = (0.2, 0.5)
COP_MOVE_CELLS = 2.0
TREND_GROUPS = ("decaying", "steady", "rising")
_BOUND = 1e6  # largest magnitude of a release predictor's parameters (see __post_init__)
PREDICTOR_FORMAT = "dtwm_release_predictor"
PREDICTOR_VERSION = 1

# The paper's table (training clips of EgoTouch), shown beside the measured values.
PAPER_TABLE = {
    "merged_change": (0.050, 0.062),
    "hand_change": (0.168, 0.210),
    "force_change_20": (0.461, 0.606),
    "force_change_50": (0.224, 0.364),
    "cop_move": (0.478, 0.623),
    "release_decaying": (0.163, 0.168),
    "release_steady": (0.066, 0.098),
    "release_rising": (0.116, 0.171),
    "auc_base": (0.723, 0.627),
    "auc_full": (0.735, 0.649),
}


# --------------------------------------------------------------------------- per clip
@dataclass
class ContactSeries:
    """Per-frame contact of a set of clips (N clips, T frames, 2 hands)."""

    force: np.ndarray
    """(N, T, 2) float64 sum of pressure taxels."""
    area: np.ndarray
    """(N, T, 2) float64 share of pressed taxels."""
    in_contact: np.ndarray
    """(N, T, 2) bool."""
    cop: np.ndarray
    """(N, T, 2, 2) float64 centre of pressure (row, col), NaN without pressure."""
    episode: np.ndarray
    """(N,) str episode id of each clip (the grouping unit of cross-validation and bootstrap)."""

    def __post_init__(self):
        n, t = self.force.shape[:2]
        if t < CHUNKS[2][1]:
            raise ValueError(f"contact series need at least {CHUNKS[2][1]} frames, got {t}")
        for name, shape in (("area", (n, t, 2)), ("in_contact", (n, t, 2)), ("cop", (n, t, 2, 2))):
            if getattr(self, name).shape != shape:
                raise ValueError(f"ContactSeries.{name} must be {shape}, got {getattr(self, name).shape}")
        self.episode = np.asarray(self.episode, dtype=object)
        if self.episode.shape != (n,):
            raise ValueError(f"ContactSeries.episode must be ({n},), got {self.episode.shape}")

    def __len__(self) -> int:
        return int(self.force.shape[0])

    @classmethod
    def from_pressure(cls, pressure: np.ndarray, episode: Iterable[str]) -> "ContactSeries":
        """From (N, T, 2, 21, 21) pressure (NaN or 0 off-hand) and N episode ids."""
        c = pressure_contact(np.asarray(pressure))
        return cls(c.force, c.contact_area, c.in_contact, c.cop, np.asarray(list(episode), dtype=object))

    @classmethod
    def concat(cls, parts: list["ContactSeries"]) -> "ContactSeries":
        if not parts:
            raise ValueError("no clips to compute contact statistics on")
        return cls(*(np.concatenate([getattr(p, f) for p in parts]) for f in
                     ("force", "area", "in_contact", "cop", "episode")))


def observed_trend(force: np.ndarray) -> np.ndarray:
    """(..., T>=13, 2) force -> (..., 2) observed trend; NaN where the frame-12 force is 0."""
    early = force[..., TREND_EARLY[0]:TREND_EARLY[1], :].mean(axis=-2)
    late = force[..., TREND_LATE[0]:TREND_LATE[1], :].mean(axis=-2)
    last = force[..., LAST_OBS, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(last > 0, (late - early) / last, np.nan)


def release_features(pressure: np.ndarray) -> np.ndarray:
    """Observed pressure (..., 13, 2, 21, 21) (NaN or 0 off-hand) -> (..., 2, 4) per-hand features
    in ``keys.RELEASE_FEATURES`` order: force and contact area at the last observed frame,
    observed trend (0 where undefined) and in_contact (1.0 / 0.0) at the last observed frame.

    The ROS node calls this on its ``ObservedWindow.pressure``; ``dtwm stats`` on clip frames 0-12.
    """
    pressure = np.asarray(pressure)
    if pressure.shape[-4:] != (keys.OBSERVE_FRAMES, 2, keys.GRID_SIZE, keys.GRID_SIZE):
        raise ValueError(f"release_features needs (..., 13, 2, 21, 21) pressure, got {pressure.shape}")
    c = pressure_contact(pressure)  # fields (..., 13, 2)
    trend = np.nan_to_num(observed_trend(c.force), nan=0.0)
    return np.stack(
        [c.force[..., LAST_OBS, :], c.contact_area[..., LAST_OBS, :], trend,
         c.in_contact[..., LAST_OBS, :].astype(np.float64)],
        axis=-1,
    )


def series_features(series: ContactSeries) -> np.ndarray:
    """(N, 2, 4) release features of each clip's observation, as :func:`release_features` gives."""
    trend = np.nan_to_num(observed_trend(series.force), nan=0.0)
    return np.stack([series.force[:, LAST_OBS], series.area[:, LAST_OBS], trend,
                     series.in_contact[:, LAST_OBS].astype(np.float64)], axis=-1)


# ---------------------------------------------------------------------------- chunk rates
def released(series: ContactSeries, chunk: int) -> np.ndarray:
    """(N, 2) bool: in contact at frame 12 and out of contact at some frame of the chunk."""
    a, b = CHUNKS[chunk]
    c12 = series.in_contact[:, LAST_OBS]
    return c12 & (~series.in_contact[:, a:b]).any(axis=1)


def _rate(flags: np.ndarray) -> float:
    return float(flags.mean()) if flags.size else float("nan")


def chunk_rates(series: ContactSeries, chunk: int) -> dict[str, float]:
    """The first block of the table for one chunk (shares in [0, 1]) and their denominators."""
    a, b = CHUNKS[chunk]
    c12 = series.in_contact[:, LAST_OBS]  # (N, 2)
    cc = series.in_contact[:, a:b]  # (N, L, 2)
    hand_change = (cc != c12[:, None]).any(axis=1)
    merged_change = (cc.any(axis=-1) != c12.any(axis=-1)[:, None]).any(axis=1)
    f12 = series.force[:, LAST_OBS]
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.abs(series.force[:, a:b] - f12[:, None]) / f12[:, None]  # (N, L, 2)
    rel_max = np.max(np.where(np.isfinite(rel), rel, -np.inf), axis=1)  # (N, 2)
    dist = np.linalg.norm(series.cop[:, a:b] - series.cop[:, LAST_OBS][:, None], axis=-1)  # (N, L, 2)
    has_cop = np.isfinite(dist).any(axis=1)
    cop_max = np.where(has_cop, np.max(np.where(np.isfinite(dist), dist, -np.inf), axis=1), np.nan)
    in_c = c12 & (f12 > 0)
    cop_ok = in_c & has_cop
    return {
        "merged_change": _rate(merged_change),
        "hand_change": _rate(hand_change),
        "force_change_20": _rate(rel_max[in_c] > FORCE_CHANGE[0]),
        "force_change_50": _rate(rel_max[in_c] > FORCE_CHANGE[1]),
        "cop_move": _rate(cop_max[cop_ok] > COP_MOVE_CELLS),
        "n_clips": int(len(series)),
        "n_hands": int(c12.size),
        "n_hands_in_contact": int(in_c.sum()),
        "n_hands_with_cop": int(cop_ok.sum()),
    }


def trend_groups(trend: np.ndarray) -> np.ndarray:
    """(M,) trend -> (M,) group 0 decaying / 1 steady / 2 rising: thirds by rank (stable order,
    so ties and group sizes are deterministic)."""
    order = np.argsort(trend, kind="stable")
    groups = np.empty(trend.shape[0], dtype=np.int64)
    for g, idx in enumerate(np.array_split(order, 3)):
        groups[idx] = g
    return groups


def release_by_trend(series: ContactSeries, chunk: int, force_bins: int = 5) -> dict:
    """Release rate by trend tercile, and the decaying/rising-vs-steady ratios per force fifth."""
    c12 = series.in_contact[:, LAST_OBS]
    trend = observed_trend(series.force)[c12]  # (M,), hands in contact at frame 12
    ok = np.isfinite(trend)
    trend = trend[ok]
    rel = released(series, chunk)[c12][ok]
    force = series.force[:, LAST_OBS][c12][ok]
    out: dict = {"n_hands": int(trend.size)}
    if trend.size < 3:
        out.update({f"release_{g}": float("nan") for g in TREND_GROUPS})
        out.update(ratio_decaying=float("nan"), ratio_rising=float("nan"), ratio_range=[float("nan")] * 2)
        return out
    groups = trend_groups(trend)
    rates = [_rate(rel[groups == g]) for g in range(3)]
    out.update({f"release_{name}": r for name, r in zip(TREND_GROUPS, rates)})
    out["trend_edges"] = [float(trend[groups == 0].max()), float(trend[groups == 1].max())]
    out["ratio_decaying"] = rates[0] / rates[1] if rates[1] > 0 else float("nan")
    out["ratio_rising"] = rates[2] / rates[1] if rates[1] > 0 else float("nan")
    # Within each fifth of the current force: does the trend matter beyond the force level?
    ratios = []
    for idx in np.array_split(np.argsort(force, kind="stable"), force_bins):
        r = [_rate(rel[idx][groups[idx] == g]) for g in range(3)]
        if r[1] > 0:
            ratios += [r[0] / r[1], r[2] / r[1]]
    ratios = [x for x in ratios if np.isfinite(x)]
    out["ratio_range"] = [min(ratios), max(ratios)] if ratios else [float("nan")] * 2
    return out


# ------------------------------------------------------------------------ logistic model
def design_matrix(features: np.ndarray, use_trend: bool, trend_clip: float) -> np.ndarray:
    """(..., 4) release features -> (..., 2 or 4) model inputs: force, area[, trend, |trend|]."""
    force, area, trend = features[..., 0], features[..., 1], features[..., 2]
    cols = [force, area]
    if use_trend:
        t = np.clip(np.nan_to_num(trend, nan=0.0), -trend_clip, trend_clip)
        cols += [t, np.abs(t)]
    return np.stack(cols, axis=-1).astype(np.float64)


def model_inputs(use_trend: bool) -> tuple[str, ...]:
    return ("force", "contact_area", "trend", "abs_trend") if use_trend else ("force", "contact_area")


@dataclass
class ReleasePredictor(FormatDocument):
    """Logistic model of a release within a chunk, for a hand in contact at the last observed
    frame. Pure numpy at prediction time (no scikit-learn needed in the node); ``save`` /
    ``load`` write and read it as JSON."""

    DOC_FORMAT = PREDICTOR_FORMAT
    DOC_NAME = "release predictor"
    DOC_HINT = "fit it with `dtwm stats`"

    chunk: int
    """1: release within the next 16 frames; 2: within frames 17-32 after the last observed one."""
    use_trend: bool
    """Whether the observed trend (value and magnitude) is a model input."""
    mean: np.ndarray
    """(F,) input means (standardisation before the linear model)."""
    scale: np.ndarray
    """(F,) input standard deviations (> 0)."""
    coef: np.ndarray
    """(F,) logistic coefficients on the standardised inputs."""
    intercept: float
    """Logistic intercept."""
    trend_clip: float = 3.0
    """The trend is clipped to +-this before entering the model."""
    metrics: dict = field(default_factory=dict)
    """Fit report: samples, positive rate, cross-validated AUC (what `dtwm stats` measured)."""

    def __post_init__(self):
        # Bounds, not only finiteness: with finite features (the window guarantees them),
        # |mean|, |coef|, |intercept| <= 1e6 and scale >= 1e-12 keep every logit finite, so a
        # corrupt file can never turn into a NaN probability reported as OK.
        if self.chunk not in CHUNKS:
            raise ValueError(f"chunk must be one of {tuple(CHUNKS)}, got {self.chunk}")
        n = len(model_inputs(self.use_trend))
        for name in ("mean", "scale", "coef"):
            arr = np.asarray(getattr(self, name), dtype=np.float64)
            if arr.shape != (n,) or not np.all(np.isfinite(arr)) or np.abs(arr).max() > _BOUND:
                raise ValueError(f"ReleasePredictor.{name} must be {n} finite values of magnitude "
                                 f"<= {_BOUND:g}, got {arr.tolist() if arr.size <= 8 else arr.shape}")
            setattr(self, name, arr)
        if np.any(self.scale < 1e-12):
            raise ValueError(f"ReleasePredictor.scale must be >= 1e-12, got {self.scale.tolist()}")
        self.intercept, self.trend_clip = float(self.intercept), float(self.trend_clip)
        if not (math.isfinite(self.intercept) and abs(self.intercept) <= _BOUND):
            raise ValueError(f"ReleasePredictor.intercept must be finite, |.| <= {_BOUND:g}, got {self.intercept}")
        if not (math.isfinite(self.trend_clip) and self.trend_clip > 0):
            raise ValueError(f"ReleasePredictor.trend_clip must be a positive number, got {self.trend_clip}")

    @property
    def horizon(self) -> tuple[int, int]:
        """[first, last] frame after the last observed one that the prediction covers."""
        a, b = CHUNKS[self.chunk]
        return a - LAST_OBS, b - 1 - LAST_OBS

    def predict_proba(self, features: np.ndarray) -> np.ndarray:
        """(..., 4) release features (``keys.RELEASE_FEATURES``) -> (...,) probability in [0, 1].

        The probability is that of a hand in contact; for a hand not in contact (feature
        ``in_contact`` 0) a release is undefined and the caller should ignore the value.
        """
        features = np.asarray(features, dtype=np.float64)
        if features.shape[-1] != len(keys.RELEASE_FEATURES):
            raise ValueError(f"features must end in {len(keys.RELEASE_FEATURES)}, got {features.shape}")
        if not np.isfinite(features).all():
            raise ValueError(f"release features must be finite, got {features.tolist()}")
        z = (design_matrix(features, self.use_trend, self.trend_clip) - self.mean) / self.scale
        logit = z @ self.coef + self.intercept
        return 1.0 / (1.0 + np.exp(-np.clip(logit, -50, 50)))

    def release_probability(self, pressure: np.ndarray) -> np.ndarray:
        """Observed pressure (13, 2, 21, 21) -> (2,) release probability, NaN for a hand not in contact."""
        feats = release_features(pressure)
        p = self.predict_proba(feats)
        return np.where(feats[..., 3] > 0, p, np.nan)

    @classmethod
    def fit(cls, features: np.ndarray, labels: np.ndarray, chunk: int, use_trend: bool = True,
            trend_clip: float = 3.0, C: float = 1.0, metrics: dict | None = None) -> "ReleasePredictor":
        """Fit on (M, 4) features of hands in contact and (M,) release labels."""
        from sklearn.linear_model import LogisticRegression

        labels = np.asarray(labels, dtype=bool)
        if labels.size == 0 or labels.all() or not labels.any():
            raise ValueError("release predictor needs both released and kept hands to fit")
        x = design_matrix(np.asarray(features, dtype=np.float64), use_trend, trend_clip)
        mean, scale = x.mean(axis=0), x.std(axis=0)
        scale = np.where(scale > 1e-12, scale, 1.0)
        model = LogisticRegression(C=C, max_iter=1000).fit((x - mean) / scale, labels)
        report = {"n_samples": int(labels.size), "positive_rate": float(labels.mean())}
        report.update(metrics or {})
        return cls(chunk=chunk, use_trend=use_trend, mean=mean, scale=scale, coef=model.coef_[0],
                   intercept=float(model.intercept_[0]), trend_clip=trend_clip, metrics=report)

    def to_dict(self) -> dict:
        return {
            "format": PREDICTOR_FORMAT, "version": PREDICTOR_VERSION, "chunk": self.chunk,
            "horizon_frames": list(self.horizon), "input_features": list(keys.RELEASE_FEATURES),
            "model_inputs": list(model_inputs(self.use_trend)), "use_trend": self.use_trend,
            "trend_clip": self.trend_clip, "mean": self.mean.tolist(), "scale": self.scale.tolist(),
            "coef": self.coef.tolist(), "intercept": self.intercept, "metrics": self.metrics,
        }

    @classmethod
    def _from_doc(cls, doc: dict, path: Path) -> "ReleasePredictor":
        """``doc``: an object whose ``format`` :meth:`load` has checked."""
        if doc.get("input_features") != list(keys.RELEASE_FEATURES):
            raise ValueError(f"{path}: field 'input_features' must be {list(keys.RELEASE_FEATURES)}")
        try:
            return cls(chunk=int(doc["chunk"]), use_trend=bool(doc["use_trend"]), mean=doc["mean"],
                       scale=doc["scale"], coef=doc["coef"], intercept=doc["intercept"],
                       trend_clip=float(doc.get("trend_clip", 3.0)), metrics=doc.get("metrics", {}))
        except KeyError as exc:
            raise ValueError(f"{path}: field {exc.args[0]!r} missing") from None
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{path}: {exc}") from exc


def load_release_predictors(folder: str | Path) -> tuple[dict[int, ReleasePredictor], dict[int, str]]:
    """Both chunks' predictors of a checkpoint folder: (predictors, errors) by chunk. A missing or
    corrupt file is left out and its error (naming the file) returned, so a caller can report the
    release probability as unavailable (WARN) instead of publishing NaN under an OK status."""
    models, errors = {}, {}
    for chunk, name in keys.RELEASE_PREDICTOR_FILES.items():
        try:
            models[chunk] = ReleasePredictor.load(Path(folder) / name)
        except (OSError, ValueError) as exc:
            errors[chunk] = str(exc)
    return models, errors


# ------------------------------------------------------------------------------ AUC
def weighted_auc(scores: np.ndarray, labels: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """ROC AUC of ``scores`` (n,) for ``labels`` (n,) under each row of ``weights`` (B, n)
    (ties count one half). With unit weights this is the ordinary AUC; with bootstrap
    multiplicities it is the AUC of the resample, without materialising it."""
    weights = np.atleast_2d(np.asarray(weights, dtype=np.float64))
    order = np.argsort(scores, kind="stable")
    s, y, w = scores[order], labels[order].astype(np.float64), weights[:, order]
    starts = np.flatnonzero(np.r_[True, s[1:] != s[:-1]])  # first index of each tie group
    pos = np.add.reduceat(w * y, starts, axis=1)  # (B, G)
    neg = np.add.reduceat(w * (1.0 - y), starts, axis=1)  # (B, G)
    below = np.cumsum(neg, axis=1) - neg  # negatives strictly below each group
    denom = pos.sum(axis=1) * neg.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(denom > 0, (pos * (below + 0.5 * neg)).sum(axis=1) / denom, np.nan)


def grouped_oof_proba(x: np.ndarray, y: np.ndarray, groups: np.ndarray, n_splits: int = 5,
                      C: float = 1.0) -> np.ndarray:
    """Out-of-fold release probabilities of a standardised logistic model, ``GroupKFold`` over
    ``groups`` (episodes), so no episode is both fitted and scored. A fold whose training part
    has one class predicts that class's rate."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.model_selection import GroupKFold
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    n_groups = len(np.unique(groups))
    if n_groups < 2:
        raise ValueError(f"cross-validation with episodes as groups needs >= 2 episodes, got {n_groups}")
    oof = np.empty(y.shape[0], dtype=np.float64)
    for train, test in GroupKFold(n_splits=min(n_splits, n_groups)).split(x, y, groups):
        if y[train].all() or not y[train].any():
            oof[test] = y[train].mean()
            continue
        model = make_pipeline(StandardScaler(), LogisticRegression(C=C, max_iter=1000))
        oof[test] = model.fit(x[train], y[train]).predict_proba(x[test])[:, 1]
    return oof


def episode_bootstrap_weights(groups: np.ndarray, n_boot: int, rng: np.random.Generator):
    """Yield (b, n) row weights: each draw resamples the episodes with replacement and a row
    counts as often as its episode was drawn. Batched so memory stays bounded."""
    uniq, index = np.unique(groups, return_inverse=True)
    batch = max(1, min(n_boot, 20_000_000 // max(1, groups.size)))
    done = 0
    while done < n_boot:
        b = min(batch, n_boot - done)
        draws = rng.integers(0, uniq.size, size=(b, uniq.size))
        counts = np.zeros((b, uniq.size))
        np.add.at(counts, (np.arange(b)[:, None], draws), 1.0)
        yield counts[:, index]
        done += b


@dataclass
class EpisodeResampling(ConfigBase):
    """Resampling with episodes as the unit, shared by every analysis of the contact series
    (here and ``benchmarks/touch_oracle.py``): windows of one episode are not independent, so
    no episode is both fitted and scored, and intervals redraw whole episodes."""

    n_splits: int = 5
    """GroupKFold folds, episodes as groups."""
    n_boot: int = 2000
    """Cluster-bootstrap draws over episodes for the 95% intervals."""

    def resampling_rules(self, min_boot: int = 1) -> Rules:
        """The :func:`~dtwm_data.config_base.check_fields` rules of these two fields."""
        return {**at_least(self, 2, "n_splits"), **at_least(self, min_boot, "n_boot")}


@dataclass
class StatsConfig(EpisodeResampling):
    """Settings of the contact/force analysis (folds and bootstrap draws: the base's fields)."""

    ci: float = 0.95
    """Interval coverage."""
    seed: int = 0
    """Seed of the bootstrap generator."""
    C: float = 1.0
    """Inverse L2 strength of the logistic models."""
    trend_clip: float = 3.0
    """The trend is clipped to +-this in the logistic models."""
    force_bins: int = 5
    """Force bins for the within-force-level ratios (the paper: fifths)."""

    def __post_init__(self):
        check_fields(self, {**self.resampling_rules(), **within(self, 0, 1, "ci", closed="neither"),
                            **above(self, 0, "C", "trend_clip"), **at_least(self, 1, "force_bins")})


def release_auc(series: ContactSeries, chunk: int, config: StatsConfig) -> dict:
    """Cross-validated AUC of the base (force, area) and full (+ trend) release models, with
    bootstrap-over-episodes intervals of both and of the gain."""
    feats = series_features(series)  # (N, 2, 4)
    c12 = series.in_contact[:, LAST_OBS]
    x = feats[c12]  # (M, 4)
    y = released(series, chunk)[c12]
    groups = np.repeat(series.episode[:, None], 2, axis=1)[c12]
    out: dict = {"n_hands": int(y.size), "n_released": int(y.sum()), "n_episodes": int(len(set(groups)))}
    if y.size == 0 or y.all() or not y.any() or out["n_episodes"] < 2:
        out.update(auc_base=float("nan"), auc_full=float("nan"), auc_gain=float("nan"),
                   note="needs both outcomes and >= 2 episodes")
        return out
    scores = {}
    for name, use_trend in (("base", False), ("full", True)):
        xd = design_matrix(x, use_trend, config.trend_clip)
        scores[name] = grouped_oof_proba(xd, y, groups, config.n_splits, config.C)
        out[f"auc_{name}"] = float(weighted_auc(scores[name], y, np.ones((1, y.size)))[0])
    out["auc_gain"] = out["auc_full"] - out["auc_base"]
    rng = np.random.default_rng([config.seed, chunk])
    boot = {"base": [], "full": []}
    for w in episode_bootstrap_weights(groups, config.n_boot, rng):
        for name in boot:
            boot[name].append(weighted_auc(scores[name], y, w))
    lo, hi = 100 * (1 - config.ci) / 2, 100 * (1 + config.ci) / 2
    b = {k: np.concatenate(v) for k, v in boot.items()}
    b["gain"] = b["full"] - b["base"]
    for name, vals in b.items():
        vals = vals[np.isfinite(vals)]
        out[f"auc_{name}_ci"] = ([float(np.percentile(vals, lo)), float(np.percentile(vals, hi))] if vals.size
                                 else [float("nan")] * 2)
    return out


# ------------------------------------------------------------------------------ table
def contact_table(series: ContactSeries, config: StatsConfig | None = None) -> dict:
    """The whole appendix table for both chunks, as a JSON-ready dict."""
    config = config or StatsConfig()
    chunks = {}
    for chunk in CHUNKS:
        row = chunk_rates(series, chunk)
        row["trend"] = release_by_trend(series, chunk, config.force_bins)
        row["auc"] = release_auc(series, chunk, config)
        chunks[str(chunk)] = row
    return {
        "n_clips": len(series),
        "n_episodes": int(len(set(series.episode.tolist()))),
        "chunks": chunks,
        "chunk_frames": {str(c): [a, b - 1] for c, (a, b) in CHUNKS.items()},
        "config": {k: getattr(config, k) for k in config.__dataclass_fields__},
        "paper": {k: list(v) for k, v in PAPER_TABLE.items()},
    }


def _pct(v: float) -> str:
    return "n/a" if v is None or not np.isfinite(v) else f"{100 * v:.1f}%"


def _auc(v: float, ci=None) -> str:
    if v is None or not np.isfinite(v):
        return "n/a"
    return f"{v:.3f}" + (f" [{ci[0]:.3f}, {ci[1]:.3f}]" if ci and np.all(np.isfinite(ci)) else "")


def _num(v: float) -> str:
    return f"{v:.2f}" if v is not None and np.isfinite(v) else "n/a"


def _signed(v: float, ci) -> str:
    if not np.isfinite(v):
        return "n/a"
    return f"{v:+.3f}" + (f" [{ci[0]:+.3f}, {ci[1]:+.3f}]" if np.all(np.isfinite(ci)) else "")


def table_markdown(table: dict) -> str:
    """Markdown rendering of :func:`contact_table`, with the paper's values beside."""
    c = [table["chunks"][k] for k in ("1", "2")]
    p = PAPER_TABLE
    head = (f"Contact and force dynamics: {table['n_clips']} clips from {table['n_episodes']} "
            f"episodes, evaluation layout (observation ends at frame {LAST_OBS}).\n\n"
            "| | First chunk (frames 13 to 28) | Second chunk (frames 29 to 44) | Paper (first / second) |\n"
            "| --- | --- | --- | --- |\n")

    def row(label, f1, f2, key, fmt=_pct):
        return f"| {label} | {f1} | {f2} | {fmt(p[key][0])} / {fmt(p[key][1])} |\n"

    lines = ["| *Share of predicted chunks in which, relative to the last observed frame, ...* | | | |\n"]
    for label, key in (
        ("the contact state of the two hands taken together changes", "merged_change"),
        ("the contact state of a hand changes", "hand_change"),
        ("the force of a hand in contact changes by more than 20%", "force_change_20"),
        ("the force of a hand in contact changes by more than 50%", "force_change_50"),
        ("the centre of pressure of a hand moves by more than two cells", "cop_move"),
    ):
        lines.append(row(label, _pct(c[0][key]), _pct(c[1][key]), key))
    lines.append("| *Release within the chunk of a hand in contact at the last observed frame, "
                 "by observed force trend* | | | |\n")
    for label, g in (("decaying (lowest third)", "decaying"), ("steady (middle third)", "steady"),
                     ("rising (highest third)", "rising")):
        lines.append(row(label, _pct(c[0]["trend"][f"release_{g}"]), _pct(c[1]["trend"][f"release_{g}"]),
                         f"release_{g}"))
    ratio = [f"{_num(t['trend']['ratio_decaying'])} / {_num(t['trend']['ratio_rising'])}" for t in c]
    lines.append(f"| decaying / rising vs steady, release ratio | {ratio[0]} | {ratio[1]} | 2.5 / 1.8 (first) |\n")
    rng = [t["trend"]["ratio_range"] for t in c]
    rng_s = [f"{r[0]:.2f} to {r[1]:.2f}" if np.all(np.isfinite(r)) else "n/a" for r in rng]
    lines.append(f"| same, within each fifth of the current force | {rng_s[0]} | {rng_s[1]} | 1.2 to 4.7 (first) |\n")
    lines.append("| *Predicting release, area under the ROC curve (95% interval over episodes)* | | | |\n")
    for label, name in (("current force and contact area", "base"), ("adding the observed force trend", "full")):
        lines.append(row(label, _auc(c[0]["auc"][f"auc_{name}"], c[0]["auc"].get(f"auc_{name}_ci")),
                         _auc(c[1]["auc"][f"auc_{name}"], c[1]["auc"].get(f"auc_{name}_ci")), f"auc_{name}", fmt=_auc))
    gains = [_signed(t["auc"]["auc_gain"], t["auc"].get("auc_gain_ci", [np.nan] * 2)) for t in c]
    lines.append(f"| gain from the trend | {gains[0]} | {gains[1]} | +0.012 [+0.007, +0.018] / +0.022 |\n")
    n = [f"{t['n_hands_in_contact']} of {t['n_hands']}" for t in c]
    lines.append(f"| hands in contact at the last observed frame | {n[0]} | {n[1]} | |\n")
    return head + "".join(lines)


def write_table(table: dict, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``contact_table.md`` and ``contact_table.json`` under ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    md, js = out / keys.CONTACT_TABLE_MD, out / keys.CONTACT_TABLE_JSON
    md.write_text(table_markdown(table))
    js.write_text(json.dumps(table, indent=1, default=float) + "\n")
    return md, js


def fit_release_predictors(series: ContactSeries, table: dict | None = None,
                           config: StatsConfig | None = None) -> dict[int, ReleasePredictor]:
    """The node's predictors (with the trend) for chunks 1 and 2, fitted on every hand in
    contact at frame 12; ``table`` (from :func:`contact_table`) adds the measured AUCs."""
    config = config or StatsConfig()
    feats = series_features(series)
    c12 = series.in_contact[:, LAST_OBS]
    out = {}
    for chunk in CHUNKS:
        metrics = {}
        if table is not None:
            auc = table["chunks"][str(chunk)]["auc"]
            metrics = {k: auc[k] for k in ("auc_base", "auc_full", "auc_full_ci") if k in auc}
        out[chunk] = ReleasePredictor.fit(feats[c12], released(series, chunk)[c12], chunk,
                                          trend_clip=config.trend_clip, C=config.C, metrics=metrics)
    return out

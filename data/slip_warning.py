"""Slip and release early warning: per hand, from the observed window alone,
P(slip within 0.5 s / 1.0 s), P(release within 0.5 s / 1.0 s) and the expected time to the
next let-go. Pure numpy at prediction time; fitting (``dtwm_data.slip_fit``) uses scikit-learn.

Events (:class:`HandEvent`, the one place that says what an event is; :func:`events_of` reads
them from the synthetic world's recorded events, :func:`events_from_contact` from a contact
series):

- a *release* is the hand letting go: any let-go, whatever its cause (in the synthetic world the
  ``frame`` of a recorded event, the first release frame, after a slip or a place course);
- a *slip* is the object moving relative to the hand: in the synthetic world a recorded event of
  kind ``slip`` (the force decayed past its hidden threshold; the object falls). So every slip is
  also a release. EgoTouch records no outcome: only releases (contact lost) are known there.

Features, per hand, of the 13 observed frames (``keys.OBSERVE_FRAMES``, frame K the last):

- *touch* (:func:`touch_features`): force level, contact bit and area at K, time in contact, the
  force relative to its window peak, log force ratios K/K-j, the slope and the curvature of the
  log force, the paper's observed trend (``contact_stats.observed_trend``) and the area ratio;
- *vision* (:func:`vision_features`): what the hand track shows -- the joints' centroid at K,
  its velocity, speed and acceleration, the finger closure (fingertip-to-wrist over
  knuckle-to-wrist distance) and how it changed, and how many frames had a detection.

The *touch* detector reads both groups; its *vision-only twin* is the same detector fitted on
the vision group alone (what a camera-only robot could do). The *contact-bit rule*
(:func:`contact_rule`) warns whenever the hand is in contact.

The model (:class:`SlipWarning`) is a small multilayer perceptron with one sigmoid output per
head: P(slip within h) for h in ``SLIP_HORIZONS_S`` and P(release within h) for h in
``RELEASE_HORIZONS_S``. The release heads form a grid of the let-go time's distribution; the
expected time to the event (:func:`warning_values`) is its mean *given a let-go within the
grid's last horizon* (2 s), so a controller reads it together with the probability. The heads
are fitted at the corpus frame rate (``fps``, 30 Hz); horizons are in seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import keys
from .channels import pressure_contact
from .contact_stats import observed_trend
from .jsondoc import FormatDocument

SLIP, RELEASE = "slip", "release"
KINDS = (SLIP, RELEASE)
SLIP_HORIZONS_S = (0.5, 1.0)
RELEASE_HORIZONS_S = (0.25, 0.5, 0.75, 1.0, 1.5, 2.0)
WARN_HORIZONS_S = (0.5, 1.0)
HEADS = tuple(f"{SLIP}_{h}" for h in SLIP_HORIZONS_S) + tuple(f"{RELEASE}_{h}" for h in RELEASE_HORIZONS_S)
"""Model outputs, in order: ``slip_0.5`` = P(slip within 0.5 s), ..."""
OUTPUTS = ("slip_p_0.5s", "slip_p_1.0s", "release_p_0.5s", "release_p_1.0s", "time_to_event_s")
"""What a warning says per hand (:func:`warning_values`); the planner message's channel and the
diagnostics key names (``<hand>/<output>`` on the planner message)."""
WARN_HEADS = tuple(f"{k}_{h}" for k in KINDS for h in WARN_HORIZONS_S)
"""The heads the four probability outputs come from, in ``OUTPUTS`` order."""
TOUCH, VISION = "touch", "vision"
WARNING_FILES = keys.SLIP_WARNING_FILES
"""Checkpoint files of the touch detector and of its vision-only twin (keyed by TOUCH, VISION)."""
FORMAT = "dtwm_slip_warning"
VERSION = 1
K = keys.OBSERVED_K
EPS_FORCE = 0.05  # force floor in the log ratios: a few pressed taxels' worth, keeps logs finite
LOG_CLIP = 3.0
FINGERTIPS, KNUCKLES = (4, 8, 12, 16, 20), (5, 9, 13, 17)
TOUCH_NAMES = ("in_contact", "contact_share", "contact_run", "log_force", "area", "force_vs_peak",
               "log_ratio_1", "log_ratio_2", "log_ratio_4", "log_ratio_8", "log_ratio_12",
               "log_slope", "log_curvature", "trend", "abs_trend", "area_log_ratio_4")
VISION_NAMES = ("detected", "detected_share", "x", "y", "z", "vx", "vy", "vz", "speed",
                "speed_8", "ax", "ay", "az", "closure", "closure_change_4", "closure_change_12")
_BOUND = 1e6


# ------------------------------------------------------------------------------ events
@dataclass(frozen=True)
class HandEvent:
    """One let-go of a hand."""

    frame: int
    """First frame of the let-go (the hand no longer holds the object from here)."""
    slip: bool | None
    """True: the object slipped out; False: the hand let go of it (a place); None: unknown
    (EgoTouch, where only the contact series is known)."""
    course_start: int | None = None
    """First frame of the force course that ended in the let-go (before it the event cannot be
    foreseen); None when unknown (contact series)."""


def events_of(records: list[dict], hand: str) -> list[HandEvent]:
    """The let-gos of ``hand`` among an episode's recorded events, in frame order: the dicts of
    ``synth_events.episode_events`` (a simulated episode) or ``synth_events.read_episode_events``
    (an episode folder ``dtwm synth`` wrote). The one function that reads events from the world:
    a world that records its events differently changes only this."""
    from .synth_events import PLACE
    from .synth_events import SLIP as KIND_SLIP

    out = []
    for e in records:
        if e["kind"] not in (KIND_SLIP, PLACE):
            raise ValueError(f"event {e}: kind must be {KIND_SLIP!r} or {PLACE!r}")
        if e["hand"] == hand:
            out.append(HandEvent(int(e["frame"]), e["kind"] == KIND_SLIP, int(e["course_start"])))
    return sorted(out, key=lambda ev: ev.frame)


def content_events(content) -> dict[str, list[HandEvent]]:
    """hand -> its let-gos of a simulated episode (``synth.EpisodeContent``), through the same
    records ``dtwm synth`` writes (``synth_events.episode_events``)."""
    from .synth_events import episode_events

    records = episode_events(content.events)
    return {hand: events_of(records, hand) for hand in keys.HANDS}


def events_from_contact(in_contact: np.ndarray, min_off: int = 3) -> list[HandEvent]:
    """Let-gos of one hand from its (T,) contact bits, as the paper's appendix reads releases:
    a frame out of contact after one in contact, staying out for at least ``min_off`` frames
    (so one flickering taxel is no release). Slip unknown."""
    c = np.asarray(in_contact, dtype=bool)
    out = []
    for t in np.flatnonzero(c[:-1] & ~c[1:]) + 1:
        if not c[t:t + min_off].any() and t + min_off <= len(c):
            out.append(HandEvent(int(t), None))
    return out


def next_event_frames(events: list[HandEvent], frames: np.ndarray, slip_only: bool) -> np.ndarray:
    """(n,) frames from each of ``frames`` to the next event after it (inf when none); with
    ``slip_only`` the next slip, NaN when the events' slip flag is unknown."""
    if slip_only and any(e.slip is None for e in events):
        return np.full(len(frames), np.nan)
    ev = np.array(sorted(e.frame for e in events if e.slip or not slip_only), np.float64)
    frames = np.asarray(frames, np.float64)
    if ev.size == 0:
        return np.full(frames.shape, np.inf)
    idx = np.searchsorted(ev, frames, side="right")
    return np.where(idx < ev.size, ev[np.minimum(idx, ev.size - 1)], np.inf) - frames


# ---------------------------------------------------------------------------- features
def _log_ratio(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.clip(np.log((a + EPS_FORCE) / (b + EPS_FORCE)), -LOG_CLIP, LOG_CLIP)


def _poly_coef(y: np.ndarray, degree: int) -> np.ndarray:
    """(..., L) series -> (..., degree + 1) least-squares polynomial coefficients over frames
    -L+1..0 (highest degree first), one lstsq for every series."""
    x = np.arange(-y.shape[-1] + 1, 1, dtype=np.float64)
    design = np.vander(x, degree + 1)  # (L, d + 1)
    coef = np.linalg.pinv(design) @ y.reshape(-1, y.shape[-1]).T  # (d + 1, M)
    return coef.T.reshape(*y.shape[:-1], degree + 1)


def touch_features(force: np.ndarray, area: np.ndarray, in_contact: np.ndarray) -> np.ndarray:
    """(..., 13) force, contact area and contact bits of the observed frames -> (..., 16)
    touch features (``TOUCH_NAMES``)."""
    f, a = np.asarray(force, np.float64), np.asarray(area, np.float64)
    c = np.asarray(in_contact, bool)
    if f.shape[-1] != keys.OBSERVE_FRAMES or f.shape != a.shape or f.shape != c.shape:
        raise ValueError(f"touch_features needs matching (..., {keys.OBSERVE_FRAMES}) series, "
                         f"got {f.shape}, {a.shape}, {c.shape}")
    fk = f[..., K]
    run = np.cumprod(c[..., ::-1], axis=-1).sum(-1) / keys.OBSERVE_FRAMES  # trailing contact
    logf = np.log(f + EPS_FORCE)
    slope = _poly_coef(logf[..., -5:], 1)[..., 0]
    curv = _poly_coef(logf[..., -9:], 2)[..., 0]
    trend = np.clip(np.nan_to_num(observed_trend(f[..., None])[..., 0]), -LOG_CLIP, LOG_CLIP)
    cols = [c[..., K], c.mean(-1), run, np.log1p(fk), a[..., K],
            fk / (f.max(-1) + EPS_FORCE),
            *(_log_ratio(fk, f[..., K - j]) for j in (1, 2, 4, 8, 12)),
            slope, curv, trend, np.abs(trend), _log_ratio(a[..., K], a[..., K - 4])]
    return np.stack(cols, -1).astype(np.float64)


def _filled(series: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """(..., T, D) values with invalid frames replaced by the nearest earlier valid one (the
    first valid one before it); all-invalid rows become 0."""
    T = valid.shape[-1]
    idx = np.where(valid, np.arange(T), -1)
    idx = np.maximum.accumulate(idx, axis=-1)
    first = np.argmax(valid, axis=-1)[..., None]
    idx = np.where(idx < 0, first, idx)
    out = np.take_along_axis(series, idx[..., None], axis=-2)
    return np.where(valid.any(-1)[..., None, None], np.nan_to_num(out), 0.0)


def vision_features(joints: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """(..., 13, 21, 3) camera-frame joints (metres, NaN where undetected) and (..., 13)
    validity -> (..., 16) vision features (``VISION_NAMES``)."""
    j = np.asarray(joints, np.float64)
    v = np.asarray(valid, bool) & np.isfinite(j).all((-1, -2))
    if j.shape[-3:] != (keys.OBSERVE_FRAMES, keys.NUM_JOINTS, 3) or v.shape != j.shape[:-2]:
        raise ValueError(f"vision_features needs (..., {keys.OBSERVE_FRAMES}, 21, 3) joints and "
                         f"matching validity, got {j.shape}, {np.shape(valid)}")
    jz = np.nan_to_num(j)
    wrist = jz[..., 0, :]
    tips = np.linalg.norm(jz[..., FINGERTIPS, :] - wrist[..., None, :], axis=-1).mean(-1)
    knuckles = np.linalg.norm(jz[..., KNUCKLES, :] - wrist[..., None, :], axis=-1).mean(-1)
    closure = tips / np.maximum(knuckles, 1e-4)  # scale-free: ~2 open, ~1 closed
    series = _filled(np.concatenate([jz.mean(-2), closure[..., None]], -1), v)  # (..., 13, 4)
    cen, clo = series[..., :3], series[..., 3]
    vel = (cen[..., K, :] - cen[..., K - 3, :]) / 3.0
    acc = cen[..., K, :] - 2 * cen[..., K - 3, :] + cen[..., K - 6, :]
    speed8 = np.linalg.norm(cen[..., K, :] - cen[..., K - 8, :], axis=-1) / 8.0
    cols = [v[..., K], v.mean(-1), *np.moveaxis(cen[..., K, :], -1, 0), *np.moveaxis(vel, -1, 0),
            np.linalg.norm(vel, axis=-1), speed8, *np.moveaxis(acc, -1, 0), clo[..., K],
            clo[..., K] - clo[..., K - 4], clo[..., K] - clo[..., K - 12]]
    return np.stack(cols, -1).astype(np.float64)


def window_features(pressure: np.ndarray, joints: np.ndarray, joints_valid: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An observed window's (13, 2, 21, 21) pressure, (13, 2, 21, 3) joints and (13, 2)
    validity -> per hand (2, 16) touch features, (2, 16) vision features, (2,) contact at K.
    What the node computes on its ``ObservedWindow``."""
    c = pressure_contact(np.asarray(pressure))
    touch = touch_features(c.force.T, c.contact_area.T, c.in_contact.T)
    vision = vision_features(np.moveaxis(np.asarray(joints), 1, 0), np.asarray(joints_valid).T)
    return touch, vision, c.in_contact[K]


def contact_rule(in_contact: np.ndarray) -> np.ndarray:
    """(n,) contact bits at K -> (n, 5) warnings of the contact-bit rule: every probability
    output is the bit (warn whenever in contact), no time estimate (NaN)."""
    bit = np.asarray(in_contact, np.float64)
    return np.concatenate([np.repeat(bit[:, None], 4, 1), np.full((bit.size, 1), np.nan)], 1)


def warning_values(proba: np.ndarray) -> np.ndarray:
    """(n, len(HEADS)) head probabilities -> (n, 5) ``OUTPUTS``. The release heads are made
    monotone in the horizon (a running maximum: P(within 1 s) >= P(within 0.5 s)), and the
    slip heads capped by the release heads of the same horizon (a slip is a release); the time
    to the event is the mean let-go time given a let-go within the last horizon, NaN when that
    is not expected at all (P < 1e-6)."""
    p = np.asarray(proba, np.float64)
    rel_idx = [HEADS.index(f"{RELEASE}_{h}") for h in RELEASE_HORIZONS_S]
    cdf = np.maximum.accumulate(p[:, rel_idx], axis=1)  # (n, H)
    col = {h: i for i, h in enumerate(RELEASE_HORIZONS_S)}
    slip = [np.minimum(np.maximum.accumulate(p[:, [HEADS.index(f"{SLIP}_{h}") for h in SLIP_HORIZONS_S]],
                                             axis=1)[:, i], cdf[:, col[h]])
            for i, h in enumerate(SLIP_HORIZONS_S)]
    edges = np.array((0.0,) + RELEASE_HORIZONS_S)
    mass = np.diff(np.concatenate([np.zeros((len(p), 1)), cdf], 1), axis=1)  # (n, H)
    mid = (edges[:-1] + edges[1:]) / 2
    total = cdf[:, -1]
    with np.errstate(invalid="ignore", divide="ignore"):
        tte = np.where(total > 1e-6, (mass * mid).sum(1) / total, np.nan)
    out = [slip[SLIP_HORIZONS_S.index(h)] for h in WARN_HORIZONS_S]
    out += [cdf[:, col[h]] for h in WARN_HORIZONS_S]
    return np.stack(out + [tte], 1)


# ------------------------------------------------------------------------------- model
def _checked(name: str, value, shape: tuple) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != shape or not np.isfinite(arr).all() or (arr.size and np.abs(arr).max() > _BOUND):
        raise ValueError(f"SlipWarning.{name} must be {shape} finite values of magnitude "
                         f"<= {_BOUND:g}, got shape {arr.shape}")
    return arr


@dataclass
class SlipWarning(FormatDocument):
    """The fitted detector: standardisation, a ReLU MLP, one sigmoid per head (``HEADS``)."""

    DOC_FORMAT = FORMAT
    DOC_NAME = "slip warning"
    DOC_HINT = "fit it with `python -m dtwm_data.slip_fit`"

    inputs: str
    """``touch`` (touch and vision features) or ``vision`` (the vision-only twin)."""
    mean: np.ndarray
    """(F,) feature means."""
    scale: np.ndarray
    """(F,) feature standard deviations (> 0)."""
    weights: list
    """Per layer (F_in, F_out) weights; the last layer has len(HEADS) outputs."""
    biases: list
    """Per layer (F_out,) biases."""
    thresholds: dict = field(default_factory=dict)
    """Operating threshold per ``OUTPUTS`` probability: chosen on the fit's held-out episodes
    (the lowest whose precision's lower confidence bound reaches the target with the required
    lead, ``slip_fit.operating_threshold``; see ``metrics``)."""
    fps: float = keys.FPS
    """Frame rate the horizons were counted at."""
    metrics: dict = field(default_factory=dict)
    """Fit report: samples, held-out episodes' AUC per head, threshold rule."""

    def __post_init__(self):
        if self.inputs not in WARNING_FILES:
            raise ValueError(f"SlipWarning.inputs must be one of {tuple(WARNING_FILES)}, got {self.inputs!r}")
        n = len(self.feature_names)
        self.mean = _checked("mean", self.mean, (n,))
        self.scale = _checked("scale", self.scale, (n,))
        if (self.scale < 1e-9).any():
            raise ValueError("SlipWarning.scale must be >= 1e-9")
        if len(self.weights) != len(self.biases) or not self.weights:
            raise ValueError("SlipWarning.weights and .biases must be non-empty, one per layer")
        width, ws, bs = n, [], []
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            w = np.asarray(w, np.float64)
            out = len(HEADS) if i == len(self.weights) - 1 else (w.shape[1] if w.ndim == 2 else -1)
            ws.append(_checked(f"weights[{i}]", w, (width, out)))
            bs.append(_checked(f"biases[{i}]", b, (out,)))
            width = out
        self.weights, self.biases = ws, bs
        for name, t in self.thresholds.items():
            if name not in OUTPUTS[:4] or not 0.0 <= float(t) <= 1.0:
                raise ValueError(f"SlipWarning.thresholds[{name!r}] must be an OUTPUTS probability "
                                 f"in [0, 1], got {t}")
        self.thresholds = {k: float(v) for k, v in self.thresholds.items()}

    @property
    def feature_names(self) -> tuple[str, ...]:
        return VISION_NAMES if self.inputs == VISION else TOUCH_NAMES + VISION_NAMES

    def design(self, touch: np.ndarray | None, vision: np.ndarray) -> np.ndarray:
        """The model's input rows from the feature groups (touch ignored by the twin)."""
        return vision if self.inputs == VISION else np.concatenate([touch, vision], -1)

    def head_proba(self, x: np.ndarray) -> np.ndarray:
        """(n, F) design rows -> (n, len(HEADS)) probabilities."""
        h = (np.asarray(x, np.float64) - self.mean) / self.scale
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            h = h @ w + b
            if i < len(self.weights) - 1:
                h = np.maximum(h, 0.0)
        return 1.0 / (1.0 + np.exp(-np.clip(h, -60.0, 60.0)))

    def warn(self, touch: np.ndarray | None, vision: np.ndarray) -> np.ndarray:
        """Feature rows -> (n, 5) ``OUTPUTS`` (:func:`warning_values`)."""
        return warning_values(self.head_proba(self.design(touch, vision)))

    def to_dict(self) -> dict:
        return {"format": FORMAT, "version": VERSION, "inputs": self.inputs,
                "feature_names": list(self.feature_names), "heads": list(HEADS),
                "outputs": list(OUTPUTS), "fps": self.fps, "mean": self.mean.tolist(),
                "scale": self.scale.tolist(), "weights": [w.tolist() for w in self.weights],
                "biases": [b.tolist() for b in self.biases], "thresholds": self.thresholds,
                "metrics": self.metrics}

    @classmethod
    def _from_doc(cls, doc: dict, path: Path) -> "SlipWarning":
        try:
            inputs = str(doc["inputs"])
            names = list(VISION_NAMES if inputs == VISION else TOUCH_NAMES + VISION_NAMES)
            for key, want in (("feature_names", names), ("heads", list(HEADS))):
                if doc.get(key) != want:
                    raise ValueError(f"field {key!r} must be {want}")
            return cls(inputs=inputs, mean=doc["mean"], scale=doc["scale"],
                       weights=doc["weights"], biases=doc["biases"],
                       thresholds=doc.get("thresholds", {}), fps=float(doc.get("fps", keys.FPS)),
                       metrics=doc.get("metrics", {}))
        except KeyError as exc:
            raise ValueError(f"{path}: field {exc.args[0]!r} missing") from None
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{path}: {exc}") from exc


def load_slip_warning(folder: str | Path, inputs: str = TOUCH) -> tuple[SlipWarning | None, str | None]:
    """The checkpoint's detector (``inputs``: touch or vision) and None, or None and why it did
    not load (naming the file), so the node publishes the warning as unknown and says why."""
    path = Path(folder) / WARNING_FILES[inputs]
    try:
        model = SlipWarning.load(path)
    except (OSError, ValueError) as exc:
        return None, str(exc)
    if model.inputs != inputs:
        return None, f"{path}: field 'inputs' is {model.inputs!r}, expected {inputs!r}"
    return model, None


def window_warning(model: SlipWarning | None, pressure: np.ndarray, joints: np.ndarray,
                   joints_valid: np.ndarray, pressure_missing: np.ndarray | None = None) -> np.ndarray:
    """(2, 5) ``OUTPUTS`` per hand of an observed window; all NaN (unknown) without a model,
    where a feature is not finite, and for a touch detector where some observed frame had no
    pressure reading (``pressure_missing`` (13, 2)): the window holds zeros there, which read
    as a let-go that did not happen (a starved node emits windows whose last readings are late)."""
    if model is None:
        return np.full((2, len(OUTPUTS)), np.nan)
    touch, vision, _ = window_features(pressure, joints, joints_valid)
    out = model.warn(touch, vision)
    bad = ~np.isfinite(model.design(touch, vision)).all(-1)
    if pressure_missing is not None and model.inputs == TOUCH:
        bad |= np.asarray(pressure_missing, bool).any(0)
    out[bad] = np.nan
    return out


def horizon_frames(horizon_s: float, fps: float = keys.FPS) -> int:
    """A horizon in frames at ``fps`` (0.5 s -> 15 at 30 Hz)."""
    return int(math.floor(horizon_s * fps + 1e-9))

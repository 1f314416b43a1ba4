"""Event model of the synthetic corpus: when each hand reaches, grasps, holds and lets go, how
hard it presses, how its fingers close, and the raw glove bytes that result.

The world is built so that touch matters (paper, appendix "Contact and force dynamics of the
corpus"). While a hand holds an object its force follows a chain of *regimes* -- steady,
decaying or rising -- and the per-frame hazard of letting go grows with the magnitude of the
force trend the hand has shown over its last 13 frames, measured as the paper measures it
(:func:`trailing_trend`). So a hand whose force holds steady keeps its grasp, and one whose
force decays or rises releases two to three times as often within the next 16 frames (about
2.7x for either with the defaults, on the terciles of the observed trend). The pose is
independent of the force (a light touch and a firm press look the same on camera), so the force
trend is information the video alone does not carry. After a release the hand moves away
(``synth_world``), so the future video depends on the trend.

Timeline per hand: idle -> reach -> hold (onset ramp, regimes) -> release ramp -> retract ->
idle -> ...; the first frame is always idle, so the corpus's first-frame baseline is contact free.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import keys
from .channels import layout

# phase codes (HandEvents.phase)
IDLE, REACH, HOLD, RELEASE = 0, 1, 2, 3
# regime codes (HandEvents.regime); NONE outside contact
NONE, STEADY, DECAY, RISE, ONSET, LETGO = -1, 0, 1, 2, 3, 4
REGIME_NAMES = {STEADY: "steady", DECAY: "decaying", RISE: "rising", ONSET: "onset",
                LETGO: "release"}
GRASPS = ("pinch", "tripod", "power")
DIGITS = ("thumb", "index", "middle", "ring", "little")  # closure order (OpenPose finger order)

# Grid geometry of the gloves' raster (FORMAT.md: finger rows 2-5, thumb block columns 17-19,
# palm rows 13-17). Both maps put the thumb block on the right, so the finger block next to it
# (columns 13-15) is the index finger for either hand.
_FINGER_COLS = {1: (13, 15), 2: (9, 11), 3: (5, 7), 4: (1, 3)}
_THUMB_COLS = (17, 19)
_FINGER_ROWS = (2, 5)  # row 2 = fingertip
_THUMB_ROWS = (6, 9)  # row 6 = thumb tip
_PALM_ROWS = (13, 17)


@dataclass
class ContactDynamics:
    """Parameters of the grasp/force/release process (the planted contact effect)."""

    hazard_steady: float = 0.0024
    """Per-frame probability of starting a release while the force holds steady."""
    hazard_decaying: float = 0.026
    """Per-frame release probability once a falling trend reaches ``trend_band[1]``."""
    hazard_rising: float = 0.021
    """Per-frame release probability once a rising trend reaches ``trend_band[1]``."""
    trend_band: tuple[float, float] = (0.03, 0.08)
    """|trend| up to which the hazard stays at ``hazard_steady``, and from which it is
    ``hazard_decaying`` / ``hazard_rising`` (linear in between)."""
    regime_weights: tuple[float, float, float] = (0.26, 0.37, 0.37)
    """Probability of the next regime being steady, decaying, rising (mid-range press)."""
    regime_frames: tuple[int, int] = (30, 60)
    """Length range of a decaying or rising regime, frames (shorter when it meets a bound)."""
    steady_frames: tuple[int, int] = (40, 90)
    """Length range of a steady regime, frames."""
    change_rate: tuple[float, float] = (0.018, 0.03)
    """Per-frame log-rate of a decaying or rising press level; a regime that would cross
    ``press_min``/``press_max`` ends there instead, so every change is clearly a change."""
    steady_jitter: float = 0.01
    """Relative per-frame wobble of the press level in a steady regime."""
    press_start: tuple[float, float] = (0.22, 0.9)
    """Press level reached at the end of the onset ramp (light touch .. firm press)."""
    press_min: float = 0.16
    """Lowest press level of a hold; keeps every footprint taxel clearly pressed."""
    press_max: float = 1.0
    """Highest press level of a hold."""
    onset_frames: tuple[int, int] = (3, 6)
    """Frames from first touch to the starting press level."""
    letgo_frames: int = 3
    """Frames over which the press level falls to zero at a release."""
    idle_frames: tuple[int, int] = (8, 36)
    """Frames a hand rests between grasps (the first idle period starts the episode)."""
    reach_frames: tuple[int, int] = (14, 27)
    """Frames from leaving the rest pose to touching the object."""
    retract_frames: tuple[int, int] = (16, 27)
    """Frames the hand takes to move back to rest after letting go."""

    def __post_init__(self):
        for name in ("regime_frames", "onset_frames", "idle_frames", "reach_frames",
                     "retract_frames", "change_rate", "press_start", "steady_frames"):
            lo, hi = getattr(self, name)
            if not (0 < lo <= hi):
                raise ValueError(f"ContactDynamics.{name} must be 0 < lo <= hi, got {(lo, hi)}")
        for name in ("hazard_decaying", "hazard_rising"):
            if not (0.0 <= self.hazard_steady <= getattr(self, name) < 1.0):
                raise ValueError(f"ContactDynamics: need 0 <= hazard_steady <= {name} < 1")
        if not (0 <= self.trend_band[0] < self.trend_band[1]):
            raise ValueError(
                f"ContactDynamics.trend_band must be 0 <= lo < hi, got {self.trend_band}")
        w = self.regime_weights
        if len(w) != 3 or min(w) < 0 or sum(w) <= 0:
            raise ValueError(f"ContactDynamics.regime_weights must be 3 weights >= 0, got {w}")
        if not (0 < self.press_min < self.press_start[0] <= self.press_start[1] <= self.press_max):
            raise ValueError("ContactDynamics: need 0 < press_min < press_start <= press_max")
        if self.letgo_frames < 1:
            raise ValueError("ContactDynamics.letgo_frames must be >= 1")


@dataclass
class GraspCycle:
    """One reach-grasp-release cycle of a hand (frame indices into the episode)."""

    reach_start: int
    contact: int
    """First frame in contact (end of the reach)."""
    release: int | None
    """First frame of the release ramp; None when the episode ends while holding."""
    end: int
    """First frame after the retract (the next idle period starts here)."""
    grasp: str
    """One of GRASPS."""
    closure: np.ndarray
    """(5,) finger closure held during the grasp, DIGITS order."""


@dataclass
class HandEvents:
    """Per-frame event state of one hand."""

    phase: np.ndarray
    """(T,) int8 IDLE / REACH / HOLD / RELEASE (release ramp and retract)."""
    regime: np.ndarray
    """(T,) int8 force regime while touching (STEADY, DECAY, RISE, ONSET, LETGO), else NONE."""
    press: np.ndarray
    """(T,) float64 press level (0 when not touching); pose never depends on it."""
    closure: np.ndarray
    """(T, 5) float64 finger closure, 0 open .. 1 fist, DIGITS order."""
    cycle: np.ndarray
    """(T,) int index into ``cycles`` from reach start to retract end, -1 otherwise."""
    cycles: list[GraspCycle]


# ----------------------------------------------------------------------------- timeline
def _pick_regime(rng: np.random.Generator, press: float, dyn: ContactDynamics) -> int:
    w = np.array(dyn.regime_weights, np.float64)  # steady, decay, rise
    if press < 1.5 * dyn.press_min:
        w[1] = 0.0  # too light to decay further
    elif press > dyn.press_max / 1.5:
        w[2] = 0.0  # too firm to rise further
    return int(rng.choice([STEADY, DECAY, RISE], p=w / w.sum()))


def trailing_trend(force: np.ndarray) -> np.ndarray:
    """(T,) the paper's observed trend ending at each frame t: (mean of frames t-3..t minus mean of
    frames t-12..t-9) / force at t; frames before 0 count as 0, force <= 0 gives 0."""
    f = np.asarray(force, np.float64)
    c = np.concatenate([np.zeros(13), np.cumsum(f)])  # c[13 + t] = sum(f[:t + 1])
    t = np.arange(f.shape[0])
    late = (c[13 + t] - c[9 + t]) / 4.0
    early = (c[4 + t] - c[t]) / 4.0
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(f > 0, (late - early) / f, 0.0)
    return out


def release_hazard(trend: np.ndarray, dyn: "ContactDynamics") -> np.ndarray:
    """(T,) per-frame probability of starting a release given the (T,) trailing force trend."""
    lo, hi = dyn.trend_band
    ramp = np.clip((np.abs(trend) - lo) / (hi - lo), 0.0, 1.0)
    top = np.where(trend < 0, dyn.hazard_decaying, dyn.hazard_rising)
    return dyn.hazard_steady + (top - dyn.hazard_steady) * ramp


def _hold(rng, t0: int, T: int, dyn: ContactDynamics, regime: np.ndarray,
          press: np.ndarray) -> int | None:
    """Fill the hold that starts at ``t0``; return the first release frame (None: not in T).

    The force follows regimes; the release is drawn frame by frame from the hazard of the
    trend the force has shown over the last 13 frames, so a steady grasp persists and a
    changing one, in either direction, tends to end.
    """
    onset = int(rng.integers(dyn.onset_frames[0], dyn.onset_frames[1] + 1))
    level = float(rng.uniform(*dyn.press_start))
    segments = [(ONSET, onset, 0.0, level)]
    t = t0
    while t < T:
        kind, length, a, b = segments.pop() if segments else _next_segment(rng, level, dyn)
        stop = min(t + length, T)
        k = np.arange(stop - t, dtype=np.float64)
        if kind == ONSET:
            press[t:stop] = b * (k + 1) / length  # linear ramp up from the first touch
        elif kind == STEADY:
            press[t:stop] = a * (1.0 + dyn.steady_jitter * rng.standard_normal(stop - t))
        else:  # exponential approach to the end level over the regime
            press[t:stop] = a * (b / a) ** ((k + 1) / length)
        regime[t:stop] = kind
        lo = max(0, t - 12)
        hazard = release_hazard(trailing_trend(press[lo:stop]), dyn)[t - lo:]  # (stop - t,)
        hits = np.flatnonzero(rng.random(stop - t) < hazard)
        if hits.size:
            r = t + int(hits[0]) + 1  # the release ramp starts after the frame that decided it
            if r >= T:
                return None
            if r < stop:
                press[r:stop], regime[r:stop] = 0.0, NONE
            return r
        level = float(press[stop - 1])
        t = stop
    return None


def _next_segment(rng, level: float, dyn: ContactDynamics):
    kind = _pick_regime(rng, level, dyn)
    if kind == STEADY:
        length = int(rng.integers(dyn.steady_frames[0], dyn.steady_frames[1] + 1))
        return kind, length, level, level
    length = int(rng.integers(dyn.regime_frames[0], dyn.regime_frames[1] + 1))
    rate = float(rng.uniform(*dyn.change_rate)) * (1.0 if kind == RISE else -1.0)
    bound = dyn.press_max if kind == RISE else dyn.press_min
    end = level * np.exp(rate * length)
    if (end - bound) * rate > 0:  # would overshoot: stop at the bound at the same rate
        length = max(4, int(np.ceil(np.log(bound / level) / rate)))
        end = level * np.exp(rate * length)
    return kind, length, level, end


def _grasp_closure(rng, grasp: str) -> np.ndarray:
    """(5,) closure held in the grasp, thumb..little. Chosen per cycle, never from the force."""
    if grasp == "pinch":
        c = [0.45, 0.55, 0.62, 0.68, 0.72]
    elif grasp == "tripod":
        c = [0.45, 0.5, 0.52, 0.62, 0.68]
    else:
        c = [0.55, 0.72, 0.75, 0.76, 0.78]
    return np.clip(np.array(c) + rng.uniform(-0.06, 0.06, 5), 0.0, 0.95)


def min_jerk(n: int) -> np.ndarray:
    """(n,) minimum-jerk profile from just above 0 to 1."""
    tau = np.arange(1, n + 1, dtype=np.float64) / n
    return tau**3 * (10 - 15 * tau + 6 * tau**2)


def simulate_events(rng: np.random.Generator, num_frames: int,
                    dyn: ContactDynamics | None = None) -> HandEvents:
    """Draw one hand's timeline of ``num_frames`` frames (grasp cycles, force, closure)."""
    dyn = dyn or ContactDynamics()
    T = int(num_frames)
    if T < 1:
        raise ValueError(f"num_frames must be >= 1, got {num_frames}")
    phase = np.zeros(T, np.int8)
    regime = np.full(T, NONE, np.int8)
    press = np.zeros(T)
    cycle = np.full(T, -1, np.int64)
    cycles: list[GraspCycle] = []
    t = int(rng.integers(*dyn.idle_frames))
    while t < T:
        reach = int(rng.integers(dyn.reach_frames[0], dyn.reach_frames[1] + 1))
        contact = t + reach
        grasp = str(rng.choice(GRASPS, p=[0.35, 0.35, 0.3]))
        closure = _grasp_closure(rng, grasp)
        phase[t:contact] = REACH
        release = _hold(rng, contact, T, dyn, regime, press) if contact < T else None
        if release is None:
            end = T
            phase[contact:] = HOLD
        else:
            phase[contact:release] = HOLD
            n = min(dyn.letgo_frames, T - release)
            last = press[release - 1]
            press[release:release + n] = last * (1.0 - np.arange(1, n + 1) / dyn.letgo_frames)
            regime[release:release + n] = LETGO
            end = release + dyn.letgo_frames + int(rng.integers(*dyn.retract_frames))
            phase[release:min(end, T)] = RELEASE
        cycle[t:min(end, T)] = len(cycles)
        cycles.append(GraspCycle(t, contact, release, end, grasp, closure))
        t = end + int(rng.integers(*dyn.idle_frames))
    closure_t = _closure_track(rng, T, cycles)
    return HandEvents(phase, regime, np.maximum(press, 0.0), closure_t, cycle, cycles)


def _closure_track(rng, T: int, cycles: list[GraspCycle]) -> np.ndarray:
    """(T, 5) finger closure: relaxed at rest, pre-shaped open on the way, closed in the grasp."""
    rest = 0.2 + 0.04 * rng.standard_normal(5)
    out = np.tile(rest, (T, 1))
    for cyc in cycles:
        reach = cyc.contact - cyc.reach_start
        opened = np.full(5, 0.04)
        half = max(1, int(0.45 * reach))
        seq = [(cyc.reach_start, half, rest, opened),
               (cyc.reach_start + half, reach - half, opened, cyc.closure)]
        hold_end = cyc.release if cyc.release is not None else T
        out[cyc.contact:hold_end] = cyc.closure
        if cyc.release is not None:
            seq += [(cyc.release, 8, cyc.closure, opened), (cyc.release + 8, 16, opened, rest)]
            out[cyc.release + 24:] = rest
        for start, n, a, b in seq:
            stop = min(start + n, T)
            if stop > start:
                w = min_jerk(n)[: stop - start, None]  # (n, 1)
                out[start:stop] = a + (b - a) * w
    # A small tremor that is the same whatever the force (pressing looks like touching).
    out += 0.008 * rng.standard_normal((T, 5))
    return np.clip(out, 0.0, 1.0)


# ---------------------------------------------------------------------------- the glove
@dataclass(frozen=True)
class GloveGeometry:
    """Where the raw channels of one glove sit, derived from the corpus maps."""

    pressure_raw: np.ndarray
    """(P,) raw index of each pressure taxel, ascending (123 left, 132 right)."""
    pressure_cell: np.ndarray
    """(P, 2) representative (row, col) of each pressure taxel."""
    digit: np.ndarray
    """(P,) digit (DIGITS index) of the taxel, 5 = palm."""
    segment: np.ndarray
    """(P,) 0 at the tip .. 3 at the base of the digit; palm rows count 0..4 from the fingers."""
    flexion_raw: np.ndarray
    """(15,) raw flexion channels ordered digit-major (thumb..little), three joints each."""
    flexion_digit: np.ndarray
    """(15,) digit of each flexion channel."""


@lru_cache(maxsize=None)
def glove_geometry(hand: str) -> GloveGeometry:
    """The glove geometry of ``hand`` (cached; treat the arrays as read-only)."""
    lay = layout(hand)
    cells = lay.cells
    press_idx, flex_idx = lay.pressure_index, lay.flexion_index
    pc = cells[press_idx]
    digit = np.full(len(press_idx), 5, np.int64)
    segment = np.clip(pc[:, 0] - _PALM_ROWS[0], 0, 4)
    for d, (c0, c1) in _FINGER_COLS.items():
        sel = (pc[:, 1] >= c0) & (pc[:, 1] <= c1) & (pc[:, 0] <= _FINGER_ROWS[1])
        digit[sel], segment[sel] = d, pc[sel, 0] - _FINGER_ROWS[0]
    sel = (pc[:, 1] >= _THUMB_COLS[0]) & (pc[:, 0] >= _THUMB_ROWS[0]) & (pc[:, 0] <= _THUMB_ROWS[1])
    digit[sel], segment[sel] = 0, pc[sel, 0] - _THUMB_ROWS[0]
    fc = cells[flex_idx]
    fdigit = np.zeros(len(flex_idx), np.int64)
    for d, (c0, c1) in _FINGER_COLS.items():
        fdigit[(fc[:, 1] >= c0) & (fc[:, 1] <= c1)] = d
    order = np.lexsort((fc[:, 1], fdigit))  # digit-major, then column (joint)
    return GloveGeometry(
        pressure_raw=lay.raw_index[press_idx], pressure_cell=pc, digit=digit, segment=segment,
        flexion_raw=lay.raw_index[flex_idx][order], flexion_digit=fdigit[order],
    )


def _footprint(geo: GloveGeometry, grasp: str, rng) -> np.ndarray:
    """(P,) base weight of each pressure taxel in a grasp: where the object presses."""
    tip = (geo.segment <= 1) & (geo.digit < 5)
    w = np.zeros(len(geo.digit))
    if grasp == "pinch":
        w[tip & np.isin(geo.digit, (0, 1))] = 1.0
    elif grasp == "tripod":
        w[tip & np.isin(geo.digit, (0, 1, 2))] = 1.0
    else:
        w[geo.digit < 5] = np.where(geo.segment[geo.digit < 5] <= 1, 0.9, 0.6)
        palm = geo.digit == 5
        w[palm] = np.where(geo.segment[palm] <= 2, 0.55, 0.35)
    w *= rng.uniform(0.65, 1.25, len(w))
    return w


def _cop_drift(rng, T: int) -> np.ndarray:
    """(T, 2) slowly drifting tilt of the contact, log-weight per grid cell (row, col)."""
    steps = rng.standard_normal((T + 40, 2))
    kernel = np.exp(-0.5 * (np.arange(-20, 21) / 8.0) ** 2)
    smooth = np.stack([np.convolve(steps[:, i], kernel, mode="same") for i in range(2)], -1)
    smooth = smooth[20:20 + T]  # (T, 2)
    return 0.14 * smooth / (smooth.std() + 1e-9)


RAW_PRESS_SCALE = 85.0  # raw bytes per unit press x weight
RAW_BEND_SCALE = 92.0  # raw bytes of a fully closed finger joint
RAW_MAX = 255


def tactile_raw(events: HandEvents, hand: str, rng: np.random.Generator) -> np.ndarray:
    """(T, 256) int16 raw glove bytes of one hand for its event timeline.

    Pressure taxels in the grasp's footprint read ``rest + press * weight * 85`` (the weights
    drift slowly so the centre of pressure moves, renormalised so the drift leaves the force
    unchanged); flexion channels read ``rest + closure * 92`` per joint; every channel carries
    +-1 byte of sensor noise.
    """
    geo = glove_geometry(hand)
    T = events.press.shape[0]
    raw = rng.uniform(0.0, 4.0, keys.RAW_CHANNELS)[None, :] + np.zeros((T, 1))  # (T, 256)
    raw[:, geo.pressure_raw] += rng.uniform(0.0, 3.0, len(geo.pressure_raw))
    weights = np.zeros((T, len(geo.pressure_raw)))  # (T, P)
    drift = _cop_drift(rng, T)
    centre = geo.pressure_cell.mean(axis=0)
    for k, cyc in enumerate(events.cycles):
        sel = events.cycle == k
        base = _footprint(geo, cyc.grasp, rng)
        tilt = np.exp(drift[sel] @ (geo.pressure_cell - centre).T)  # (n, P)
        w = base * tilt
        w *= base.sum() / np.maximum(w.sum(axis=1, keepdims=True), 1e-9)
        weights[sel] = np.minimum(w, 1.4)
    raw[:, geo.pressure_raw] += events.press[:, None] * weights * RAW_PRESS_SCALE
    joint_gain = np.tile([0.85, 1.0, 0.8], 5)  # (15,) MCP/PIP/DIP-like sensitivity
    bend = events.closure[:, geo.flexion_digit]  # (T, 15)
    raw[:, geo.flexion_raw] += 10.0 + RAW_BEND_SCALE * joint_gain * bend
    raw += 0.5 * rng.standard_normal(raw.shape)
    return np.clip(np.rint(raw), 0, RAW_MAX).astype(np.int16)

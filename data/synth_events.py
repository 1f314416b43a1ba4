"""Event model of the synthetic corpus: when each hand reaches, grasps, holds and lets go, how
hard it presses, how its fingers close, and the raw glove bytes that result.

Touch decides the future here, at any moment, and the frames cannot show it coming
(``benchmarks/touch_oracle.py`` measures it at windows ending at every K). The force of a holding
hand runs continuously; nothing is tied to a frame grid or to where the clip cache starts its
clips:

- *steady*: after the onset ramp the grip holds its level with a 1% wobble. On every frame of
  a steady grip a *course* begins with probability ``course_hazard`` (a memoryless, Poisson-timed
  regime switch, so a course can begin at any frame, whatever the hold's age);
- *slip* (a decaying force): the force decays, faster and faster; once it falls below a hidden
  per-grasp share of the grip level the object slips out and falls to the table, and the hand
  withdraws at once;
- *place* (a rising force): the hand presses the object down; once the force passes a hidden
  per-grasp multiple of the grip level the hand lets go, the object stays where it was put, and
  the hand withdraws at once.

A course lasts 1 to 1.5 s (``ContactDynamics.course_frames``) before its threshold, so the
force trend leads the release by at least ``MIN_LEAD`` frames: touch can foresee the release from a
window ending at any K. The choice of course and its start depend neither on how long the hand
has held nor on anything visible, and the pose never depends on the force (a light and a firm
grip look the same on camera): the frames and the hand tracks do not foretell a release, the
force does.

Timeline per hand: idle -> reach -> hold (onset ramp, steady grip, maybe slip or place) ->
release (let-go ramp and retract) -> idle -> ...; the first frame is always idle, so the
corpus's first-frame baseline is contact free.

**Recorded events** (the ground truth a slip/release warning is scored against):
:func:`episode_events` turns an episode's :class:`HandEvents` into a list of dicts, one per
release, sorted by frame::

    {"hand": "left" | "right", "kind": "slip" | "place",
     "frame": first frame of the release (the object is lost / let go; the hand moves),
     "course_start": first frame of the decaying (slip) or rising (place) force course,
     "contact": first frame of the grasp, "threshold": the hidden share / multiple}

``dtwm synth`` writes that list as ``synth_events.json`` (``EVENTS_FILE``) in every episode
folder (``{"version": WORLD_VERSION, "events": [...]}``); :func:`read_episode_events` reads it
back. Frames are episode frame indices (0 = the first row of ``jq_pressure.json``). A warning
raised from a window ending at frame K is *early* for an event with
``course_start <= K < frame``; an event is unforeseeable before ``course_start``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import keys
from .channels import layout
from .config_base import ConfigBase

# phase codes (HandEvents.phase)
IDLE, REACH, HOLD, RELEASE = 0, 1, 2, 3
# regime codes (HandEvents.regime); NONE outside contact. DECAY leads to a slip, RISE to a place.
NONE, STEADY, DECAY, RISE, ONSET, LETGO = -1, 0, 1, 2, 3, 4
SLIP, PLACE = "slip", "place"  # GraspCycle.outcome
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


def _check_range(owner: str, name: str, lo, hi) -> None:
    if not (0 < lo <= hi):
        raise ValueError(f"{owner}.{name} must be 0 < lo <= hi, got {(lo, hi)}")


WORLD_VERSION = 3
"""Version of the synthetic world's event model (3: continuous force dynamics; 2:
decisions on the 49-frame clip grid). Written into ``synth_info.json`` and ``EVENTS_FILE``; the
clip cache redoes an episode whose corpus carries another version."""
EVENTS_FILE = "synth_events.json"
MIN_LEAD = keys.OBSERVED_K
"""Fewest frames a force course may lead its release by (the observed window's length)."""


@dataclass
class ContactDynamics(ConfigBase):
    """Parameters of the grasp/force/release process (the planted contact effect)."""

    course_hazard: float = 1.0 / 25.0
    """Per-frame probability that a steady grip begins a slip or place course (memoryless, so
    the mean steady hold is ``1 / course_hazard`` frames and a course can begin at any frame)."""
    slip_share: float = 0.6
    """Share of the courses that are slips (the rest are places)."""
    course_frames: tuple[int, int] = (30, 45)
    """Range of the frames a slip or place course takes from its start to its threshold (1 to
    1.5 s): the lead touch has over the release."""
    slip_threshold: tuple[float, float] = (0.47, 0.53)
    """Range of the hidden share of the grip level below which the object slips out."""
    place_threshold: tuple[float, float] = (1.65, 1.75)
    """Range of the hidden multiple of the grip level at which the hand lets go of a placed
    object."""
    steady_jitter: float = 0.01
    """Relative per-frame wobble of the press level in a steady grip."""
    press_start: tuple[float, float] = (0.36, 0.55)
    """Grip level reached at the end of the onset ramp (light touch .. firm grip)."""
    press_min: float = 0.16
    """Lowest press level of a hold; keeps every footprint taxel clearly pressed."""
    press_max: float = 1.0
    """Highest press level of a hold."""
    onset_frames: tuple[int, int] = (3, 6)
    """Frames from first touch to the grip level."""
    letgo_frames: int = 2
    """Frames over which the press level falls to zero at a release (the hand moves at once)."""
    idle_frames: tuple[int, int] = (10, 16)
    """Frames a hand rests between grasps (the first idle period starts the episode)."""
    reach_frames: tuple[int, int] = (14, 27)
    """Frames from leaving the rest pose to touching the object."""
    retract_frames: tuple[int, int] = (10, 16)
    """Frames the hand takes to move back to rest, from the first frame of the release."""

    def __post_init__(self):
        own = "ContactDynamics"
        for name in ("onset_frames", "idle_frames", "reach_frames", "retract_frames",
                     "course_frames", "press_start", "slip_threshold",
                     "place_threshold"):
            _check_range(own, name, *getattr(self, name))
        if not 0.0 < self.course_hazard < 1.0:
            raise ValueError(f"{own}.course_hazard must be in (0, 1), got {self.course_hazard}")
        if not 0.0 <= self.slip_share <= 1.0:
            raise ValueError(f"{own}.slip_share must be in [0, 1], got {self.slip_share}")
        if self.slip_threshold[1] >= 1.0 or self.place_threshold[0] <= 1.0:
            raise ValueError(f"{own}: slip_threshold must be < 1 and place_threshold > 1")
        if not (0 < self.press_min <= self.press_start[0] * self.slip_threshold[0]):
            raise ValueError(f"{own}: a slip must end above press_min: need 0 < press_min <= "
                             "press_start[0] * slip_threshold[0]")
        if self.press_start[1] * self.place_threshold[1] > self.press_max:
            raise ValueError(f"{own}: a place must end below press_max: need "
                             "press_start[1] * place_threshold[1] <= press_max")
        if self.letgo_frames < 1:
            raise ValueError(f"{own}.letgo_frames must be >= 1")
        if self.course_frames[0] < MIN_LEAD:
            raise ValueError(f"{own}: the fastest slip or place takes {self.course_frames[0]} "
                             f"frames, fewer than {MIN_LEAD} (touch could not foresee it)")


def course_profile(n: int, threshold: float) -> np.ndarray:
    """(n,) force of a slip or place course over its n frames, relative to the grip level.

    The log-force runs ``log(threshold) * (t / (n - 0.5))**2``: the course accelerates (a slip
    loosens the grip further, a press builds up), starts from the level without a step and passes
    ``threshold`` on its last frame, not before. Because it accelerates, the slope and curvature
    of a window of it tell how far along the course is, not only where it heads.
    """
    t = np.arange(1, n + 1, dtype=np.float64)
    return np.exp(math.log(threshold) * (t / (n - 0.5)) ** 2)


@dataclass
class GraspCycle:
    """One reach-grasp-release cycle of a hand (frame indices into the episode)."""

    reach_start: int
    contact: int
    """First frame in contact (end of the reach)."""
    release: int | None
    """First frame of the release (let-go ramp and retract); None when the episode ends
    holding."""
    end: int
    """First frame after the retract (the next idle period starts here)."""
    grasp: str
    """One of GRASPS."""
    closure: np.ndarray
    """(5,) finger closure held during the grasp, DIGITS order."""
    outcome: str | None = None
    """SLIP (the object falls) or PLACE (it stays where it was put); None without a release."""
    level: float = 0.0
    """Grip level of the hold (press units), which a slip or a place starts from."""
    threshold: float = float("nan")
    """The hidden share (slip) or multiple (place) of ``level`` whose passing released the
    object; NaN without a release."""
    course_start: int | None = None
    """First frame of the slip or place force course that ended in the release; None without
    a release."""


@dataclass
class HandEvents:
    """Per-frame event state of one hand."""

    phase: np.ndarray
    """(T,) int8 IDLE / REACH / HOLD / RELEASE (let-go ramp and retract)."""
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
def _steady(rng, dyn: ContactDynamics, level: float, n: int) -> np.ndarray:
    return level * (1.0 + dyn.steady_jitter * rng.standard_normal(n))


def _hold(rng, contact: int, T: int, dyn: ContactDynamics, regime: np.ndarray,
          press: np.ndarray) -> tuple[int | None, str | None, float, float, int | None]:
    """Fill the hold that starts at ``contact``; return (first release frame, outcome, grip
    level, threshold, course start), with (None, None, level, NaN, None) when the episode ends
    holding.

    Onset ramp to the grip level, a steady grip whose length is geometric (a course begins on
    each of its frames with probability ``course_hazard``, so at any frame of the episode), then
    a slip or a place that runs its accelerating course (:func:`course_profile`) until it passes
    its hidden threshold;
    the release starts on the next frame.
    """
    onset = int(rng.integers(dyn.onset_frames[0], dyn.onset_frames[1] + 1))
    level = float(rng.uniform(*dyn.press_start))
    stop = min(contact + onset, T)
    press[contact:stop] = level * np.arange(1, stop - contact + 1) / onset
    regime[contact:stop] = ONSET
    t = stop
    at = min(t + int(rng.geometric(dyn.course_hazard)) - 1, T)
    press[t:at] = _steady(rng, dyn, level, at - t)
    regime[t:at] = STEADY
    if at >= T:
        return None, None, level, math.nan, None
    t = at
    if rng.random() < dyn.slip_share:
        kind, threshold = DECAY, rng.uniform(*dyn.slip_threshold)
    else:
        kind, threshold = RISE, rng.uniform(*dyn.place_threshold)
    n = int(rng.integers(dyn.course_frames[0], dyn.course_frames[1] + 1))
    stop = min(t + n, T)
    press[t:stop] = level * course_profile(n, threshold)[:stop - t]
    regime[t:stop] = kind
    if t + n >= T:
        return None, None, level, math.nan, None
    return t + n, SLIP if kind == DECAY else PLACE, level, float(threshold), t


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
        release, outcome, level, threshold, course = (
            _hold(rng, contact, T, dyn, regime, press) if contact < T
            else (None, None, 0.0, math.nan, None))
        if release is None:
            end = T
            phase[contact:] = HOLD
        else:
            phase[contact:release] = HOLD
            n = min(dyn.letgo_frames, T - release)
            last = press[release - 1]
            press[release:release + n] = last * (1.0 - np.arange(1, n + 1) / dyn.letgo_frames)
            regime[release:release + n] = LETGO
            end = release + int(rng.integers(dyn.retract_frames[0], dyn.retract_frames[1] + 1))
            phase[release:min(end, T)] = RELEASE
        cycle[t:min(end, T)] = len(cycles)
        cycles.append(GraspCycle(t, contact, release, end, grasp, closure, outcome, level,
                                 threshold, course))
        t = end + int(rng.integers(*dyn.idle_frames))
    closure_t = _closure_track(rng, T, cycles)
    return HandEvents(phase, regime, np.maximum(press, 0.0), closure_t, cycle, cycles)


def episode_events(events: dict[str, HandEvents]) -> list[dict]:
    """Every release of an episode (hand -> its events), sorted by frame then hand: the ground
    truth of a slip/release warning (format in the module docstring)."""
    out = [{"hand": hand, "kind": c.outcome, "frame": int(c.release),
            "course_start": int(c.course_start), "contact": int(c.contact),
            "threshold": round(float(c.threshold), 6)}
           for hand, ev in events.items() for c in ev.cycles if c.release is not None]
    return sorted(out, key=lambda e: (e["frame"], e["hand"]))


def write_episode_events(folder, events: dict[str, HandEvents]) -> None:
    """Write ``EVENTS_FILE`` into an episode folder."""
    import json
    from pathlib import Path

    doc = {"version": WORLD_VERSION, "events": episode_events(events)}
    (Path(folder) / EVENTS_FILE).write_text(json.dumps(doc, indent=1) + "\n")


def read_episode_events(folder) -> list[dict]:
    """The events of an episode folder ``dtwm synth`` wrote (``EVENTS_FILE``). Raises
    FileNotFoundError (a real corpus has none) or ValueError naming the file when it is not
    this world's format."""
    import json
    from pathlib import Path

    path = Path(folder) / EVENTS_FILE
    try:
        doc = json.loads(path.read_text())
        if doc["version"] != WORLD_VERSION:
            raise ValueError(f"version {doc['version']}, expected {WORLD_VERSION}")
        events = list(doc["events"])
        for e in events:
            if e["kind"] not in (SLIP, PLACE) or e["hand"] not in keys.HANDS:
                raise ValueError(f"bad event {e}")
            if not 0 <= int(e["course_start"]) < int(e["frame"]):
                raise ValueError(f"event {e}: course_start must precede frame")
    except (KeyError, TypeError, json.JSONDecodeError, ValueError) as exc:
        raise ValueError(f"{path}: not a synthetic events file: {exc}") from exc
    return events


OPEN_FRAMES, RELAX_FRAMES = 5, 10  # after a release: the hand opens, then relaxes to rest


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
            seq += [(cyc.release, OPEN_FRAMES, cyc.closure, opened),
                    (cyc.release + OPEN_FRAMES, RELAX_FRAMES, opened, rest)]
            out[cyc.release + OPEN_FRAMES + RELAX_FRAMES:] = rest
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

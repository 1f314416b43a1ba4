"""The online observation window: stamp alignment of camera, pressure and joint streams.

:class:`StreamWindow` buffers the five stamped input streams (camera frames, each glove's
pressure grid, each hand's joints), all keyed by ``header.stamp`` in float seconds -- never by
arrival time -- and assembles :class:`ObservedWindow` objects, the predictor's input: the last
``observe_frames`` (13) camera frames and, for each frame, the pressure and joints nearest to it
in stamp within the sync tolerance. Pure Python/numpy, thread-safe (one lock), no rclpy: the node
decodes messages with ``dtwm_msg_adapters`` and feeds the arrays.

Rules (all times are stamp times):

- **Period.** The camera period is the median of the differences of the buffered camera
  stamps (``nominal_period`` until two frames are in), so a camera that is not exactly 30 Hz
  gives windows and predicted stamps at its own rate.
- **Tolerance.** ``sync_tolerance`` (default: half the observed period) is how far a pressure
  or joints stamp may be from its frame's stamp. A frame with no pressure within it gets a zero
  reading (on-hand 0, off-hand NaN) flagged in ``pressure_missing``; one with no joints message
  gets an undetected hand flagged in ``joints_missing``.
- **When a slot is final.** Pressure and joints may arrive after their camera frame (a hand
  detector runs on the frame). A frame at ``t`` is final once every side stream either has a
  message stamped at or after ``t`` (each publisher is assumed to send in stamp order, so any
  later message is farther from ``t`` than that one) or ``now >= t + max_lag``, where ``now`` is
  the ``poll`` argument or, by default, the newest stamp seen on any stream. Streams stamped like
  the camera make a frame final as soon as its own readings are in; a silent stream delays a
  window by ``max_lag`` at most. The window ends at the newest final frame ``t_K``.
- **Dropped frames.** Walking back from ``t_K``, a stamp gap of ``n`` periods between frames is
  bridged by repeating the older frame ``n - 1`` times (``frames_held``), at most
  ``max_held_frames`` per window; a longer gap means the window restarts after it. Frames closer
  than half a period to a newer one are skipped.
- **Emission.** ``poll`` returns a window when ``t_K`` is at least ``prediction_period`` (less
  half a frame period, so jitter does not skip a cycle) after the last emitted ``t_K``; the
  first complete window is emitted at once. Call it from a timer or on every camera frame.
- **Joints.** Gaps inside the window are filled by ``dtwm_data.joints.fill_observed`` (linear in 3D,
  at most ``max_gap`` frames, a valid frame needed on both sides). With ``fill_from_history`` the
  last detection before the window (at most ``max_gap`` periods earlier) anchors the left side,
  the one rule the clip cache and the hand head use offline too; nothing after ``t_K`` is
  ever used.
- **Out of order, duplicates.** Messages are inserted by stamp; a second message with the same
  stamp (within ``duplicate_tolerance``) is dropped and counted.
- **Bad stamps, outliers, restarts** (:mod:`dtwm_data.timeline`). A non-finite stamp (the
  adapters decode a ``nanosec`` outside [0, 1e9) as NaN) is dropped as ``invalid_stamp``. A
  stamp within ``max(reset_threshold, 4 periods)`` of its stream's newest continues the
  timeline. A farther one (ahead or behind) is *held*: ``outlier_confirm`` consecutive,
  distinct held stamps that agree with each other (a repeat of a held stamp is a
  ``duplicate``) make a new timeline and are inserted (nothing lost); held
  stamps followed by one back on the old timeline are dropped as ``outlier_stamp`` -- a single
  frame stamped 1000 s ahead never becomes the newest stamp. A confirmed timeline *behind* the
  camera's (a bag on ``--loop``, a clock reset) restarts the window: the camera buffer is
  cleared, so are side streams still on the old timeline, the emission schedule is reset, and
  ``restarts`` counted (or ``camera/outlier_stamp`` when fewer than ``outlier_confirm`` frames
  were discarded: a first frame stamped far off is an outlier, not a timeline). A side stream
  that jumps back while the camera is still on the old timeline waits for the camera's restart
  (up to 1 s of messages, held), which clears the side buffers on the old timeline; one whose
  jump is confirmed on its own clears its own buffer (``<stream>/restart``). Either way old and
  new messages with overlapping stamps never mix. A confirmed timeline ahead (a stream resuming
  after a pause) is counted as ``<stream>/jump_forward``.
- **Pressure values** (:mod:`dtwm_data.pressure_quality`, the valid range from FORMAT.md): each
  reading is kept, clipped (slightly outside [0, 1]), repaired (some on-hand cells NaN -> 0),
  rejected (+-inf, or outside [-0.05, 1.5]) or dead (every on-hand cell NaN). A rejected or dead
  reading is no reading: its slot is zeros on-hand with ``pressure_missing`` set, and
  ``ObservedWindow.pressure_quality`` says why. On-hand values handed on are always finite.
- **Task.** A task longer than ``keys.MAX_TASK_CHARS`` is refused (``task/too_long``).
- **Memory.** Every buffer is a bounded sorted list (``camera_capacity`` frames,
  ``stream_capacity`` messages per side stream); the oldest entry is evicted first, and a message
  older than everything in a full buffer is dropped as ``too_old``.

Counters (``counters()``), all counts of messages unless said otherwise. Per stream (``camera``,
``pressure/left``, ``pressure/right``, ``joints/left``, ``joints/right``): ``<stream>/received``,
``<stream>/duplicate``, ``<stream>/too_old``, ``<stream>/evicted``, ``<stream>/invalid_stamp``,
``<stream>/outlier_stamp``, ``<stream>/jump_forward``, ``<stream>/restart`` (side streams).
Per glove (``pressure/<hand>/...``, messages received with such values): ``clipped``,
``nan_cells`` (some on-hand cells NaN, set to 0), ``nonfinite`` (+-inf cells: rejected),
``out_of_range`` (outside the clip band: rejected), ``dead``. Others: ``restarts`` (camera),
``camera/missed_frames`` (frames missing between consecutive camera stamps on one timeline,
counted in measured periods as each frame arrives), ``camera/shape_change``, ``task/too_long``,
``windows_emitted``, ``frames_held``, and per emitted window slot
``pressure/<hand>/missing_slots`` (no usable reading), ``joints/<hand>/missing_slots``,
``joints/<hand>/filled_slots``.
"""

from __future__ import annotations

import math
import threading
from collections import Counter
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from . import keys
from .channels import layout
from .config_base import ConfigBase, check_fields
from .joints import fill_observed
from .observed_window import ObservedWindow
from .pressure_quality import PressureQuality, check_grid
from .timeline import StampBuffer, TimelineGuard

CAMERA = "camera"
PRESSURE_STREAMS = {h: f"pressure/{h}" for h in keys.HANDS}
JOINT_STREAMS = {h: f"joints/{h}" for h in keys.HANDS}
SIDE_STREAMS = tuple(PRESSURE_STREAMS.values()) + tuple(JOINT_STREAMS.values())
STREAMS = (CAMERA,) + SIDE_STREAMS


# ------------------------------------------------------------------------------ config
@dataclass
class WindowConfig(ConfigBase):
    """Alignment and buffering parameters of :class:`StreamWindow`."""

    observe_frames: int = keys.OBSERVE_FRAMES
    """Frames per window (the paper's K + 1 = 13)."""
    prediction_period: float = 1.0
    """Seconds of stamp time between emitted windows."""
    sync_tolerance: float | None = None
    """Max |stamp difference| between a frame and its pressure/joints; None = half the period."""
    max_lag: float = 0.15
    """Seconds after a frame's stamp to wait for its late pressure/joints before finalising it."""
    nominal_period: float = 1.0 / keys.FPS
    """Camera period assumed until two frames have arrived."""
    max_held_frames: int = 2
    """Dropped camera frames one window may bridge by repeating the previous frame."""
    reset_threshold: float = 0.5
    """Seconds (at least ``4`` periods) a stamp may lie before or after its stream's newest and
    still continue that timeline; farther stamps are held as possible outliers."""
    outlier_confirm: int = 3
    """Consecutive, mutually consistent off-timeline stamps that make a new timeline (restart
    on a jump back); fewer, followed by a stamp on the old timeline, are dropped as outliers."""
    duplicate_tolerance: float = 1e-6
    """Stamps closer than this are the same message."""
    context_frames: int = 0
    """Camera frames before each window's first slot that the window also carries
    (``ObservedWindow.context``), for a forecast that reads a longer past than the model (the
    motion layer's camera forecast). Only frames one period apart are taken."""
    camera_capacity: int = 0
    """Camera frames kept. 0: what a window needs at the measured camera period (observe_frames
    + context_frames + the frames of ``max_lag`` + ``CAMERA_SLACK``: 20 at 30 Hz, 24 at 60 Hz);
    else a fixed count > observe_frames + context_frames. A full-size frame is ~0.9 MB."""
    stream_capacity: int = 256
    """Messages kept per side stream (also the joint history used for gap filling)."""
    max_gap: int = keys.MAX_INTERP_GAP
    """Longest joint gap (frames) filled by interpolation."""
    fill_from_history: bool = True
    """Anchor joint gap filling on the last detection before the window."""
    task: str = ""
    """Fallback task when none was set."""

    def __post_init__(self):
        def positive(v) -> bool:
            return math.isfinite(v) and v > 0

        rules = {
            "observe_frames": (self.observe_frames >= 1, "must be >= 1"),
            "prediction_period": (positive(self.prediction_period), "must be a positive number"),
            "nominal_period": (positive(self.nominal_period), "must be a positive number"),
            "reset_threshold": (positive(self.reset_threshold), "must be a positive number"),
            "sync_tolerance": (self.sync_tolerance is None or positive(self.sync_tolerance),
                               "must be None or > 0"),
            "max_lag": (math.isfinite(self.max_lag) and self.max_lag >= 0, "must be >= 0"),
            "max_held_frames": (self.max_held_frames >= 0, "must be >= 0"),
            "duplicate_tolerance": (0 <= self.duplicate_tolerance < self.nominal_period / 2,
                                    "must be in [0, nominal_period / 2)"),
            "context_frames": (self.context_frames >= 0, "must be >= 0"),
            "camera_capacity": (self.camera_capacity == 0 or
                                self.camera_capacity >= self.observe_frames + self.context_frames + 1,
                                "must be 0 (sized from the camera period) or exceed "
                                "observe_frames + context_frames"),
            "stream_capacity": (self.stream_capacity >= 2, "must be >= 2"),
            "max_gap": (self.max_gap >= 0, "must be >= 0"),
            "outlier_confirm": (self.outlier_confirm >= 1, "must be >= 1"),
        }
        check_fields(self, rules)


MISSED_AFTER = 8
"""Camera frames on a timeline before gaps in it are counted as ``camera/missed_frames``."""
CAMERA_SLACK = 2
"""Camera frames kept beyond a window's own and the ``max_lag`` wait (stamp jitter)."""


# ------------------------------------------------------------------------------ window
def _check_hand(hand: str) -> None:
    if hand not in keys.HANDS:
        raise ValueError(f"hand must be one of {keys.HANDS}, got {hand!r}")


class StreamWindow:
    """Stamp-aligned buffer of the input streams that emits :class:`ObservedWindow` objects.

    ``StreamWindow(config)`` or ``StreamWindow(**config_fields)``. Feed it with
    :meth:`add_frame`, :meth:`add_pressure`, :meth:`add_joints` (and :meth:`set_task`) in any
    order and from any thread; call :meth:`poll` from a timer or after each camera frame.
    """

    def __init__(self, config: WindowConfig | None = None, **overrides: Any):
        if config is None:
            config = WindowConfig(**overrides)
        elif overrides:
            values = {f.name: getattr(config, f.name) for f in fields(config)}
            config = WindowConfig(**{**values, **overrides})
        self._lock = threading.Lock()
        self._counters: Counter = Counter()
        self._buffers = {s: StampBuffer(s, 0, self._counters, config.duplicate_tolerance) for s in STREAMS}
        self.config = config
        self._guards = {s: TimelineGuard() for s in STREAMS}
        self._onhand = {h: layout(h).onhand for h in keys.HANDS}
        self._frame_shape: tuple | None = None
        self._last_emit: float | None = None
        self._task = config.task
        self.waiting_for = "camera"
        """Why the last :meth:`poll` returned None: 'camera' (too few frames), 'inputs' (newest
        frames not final yet), 'gap' (a camera gap too long to bridge), 'schedule'."""

    @property
    def config(self) -> WindowConfig:
        return self._config

    @config.setter
    def config(self, config: WindowConfig) -> None:
        """Applies at once; a buffer over its new capacity drops its oldest entries (evicted)."""
        with self._lock:
            self._config = config
            for s in self._buffers:
                self._resize(s, self._camera_capacity() if s == CAMERA else config.stream_capacity)

    # ---------------------------------------------------------------------- feeding
    def add_frame(self, stamp: float, rgb: np.ndarray) -> bool:
        """A camera frame, (H, W, 3) uint8 RGB (kept by reference; do not modify it later).
        False: not used (invalid stamp, duplicate, too old, an outlier dropped)."""
        rgb = np.asarray(rgb)
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError(f"camera frame must be (H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")
        with self._lock:
            self._resize(CAMERA, self._camera_capacity())  # the period may have changed
            return self._admit(CAMERA, stamp, rgb)

    def add_pressure(self, hand: str, stamp: float, grid: np.ndarray) -> bool:
        """One glove's (21, 21) pressure grid (off-hand cells are set to NaN). Its values are
        checked (:mod:`dtwm_data.pressure_quality`): clipped, repaired, or -- rejected or dead
        -- kept only as the reason the frame has no reading; each class is counted."""
        _check_hand(hand)
        grid = np.asarray(grid, dtype=np.float32)
        if grid.shape != (keys.GRID_SIZE, keys.GRID_SIZE):
            raise ValueError(f"{hand} pressure grid must be (21, 21), got {grid.shape}")
        check = check_grid(grid, self._onhand[hand])
        stream = PRESSURE_STREAMS[hand]
        dead = check.quality == PressureQuality.DEAD
        with self._lock:
            for key, n in (("dead", dead), ("nonfinite", check.inf_cells),
                           ("out_of_range", check.out_of_band), ("clipped", check.clipped),
                           ("nan_cells", check.nan_cells and not dead)):
                if n:
                    self._counters[f"{stream}/{key}"] += 1  # messages, not cells
            return self._admit(stream, stamp, (check.grid, check.quality))

    def add_joints(self, hand: str, stamp: float, joints: np.ndarray | None) -> bool:
        """One hand's (21, 3) joints, or None when the hand was not detected in that frame."""
        _check_hand(hand)
        if joints is not None:
            joints = np.asarray(joints, dtype=np.float32)
            if joints.shape != (keys.NUM_JOINTS, 3):
                raise ValueError(f"{hand} joints must be (21, 3), got {joints.shape}")
            if not np.isfinite(joints).all():
                joints = None
        with self._lock:
            return self._admit(JOINT_STREAMS[hand], stamp, joints)

    def set_task(self, task: str) -> bool:
        """The task (name or instruction) for the next windows. A task longer than
        ``keys.MAX_TASK_CHARS`` is refused (``task/too_long``): False, the previous one stays."""
        task = str(task)
        with self._lock:
            if len(task) > keys.MAX_TASK_CHARS:
                self._counters["task/too_long"] += 1
                return False
            self._task = task
            return True

    def reset(self) -> None:
        """Forget all buffered data and the emission schedule (counters are kept)."""
        with self._lock:
            for s, buf in self._buffers.items():
                buf.clear()
                self._guards[s].clear()
            self._frame_shape, self._last_emit = None, None

    def _admit(self, stream: str, stamp: float, item: Any) -> bool:
        """Count the message and put it on its stream's timeline (see the module docstring:
        invalid stamps, outliers, restarts). Lock held."""
        self._counters[f"{stream}/received"] += 1
        if not math.isfinite(stamp):
            self._counters[f"{stream}/invalid_stamp"] += 1
            return False
        stamp = float(stamp)
        buf = self._buffers[stream]
        thr, confirm = self.config.reset_threshold, self.config.outlier_confirm
        if buf.newest is not None and abs(stamp - buf.newest) > thr:  # else no median needed
            period = self._period()
            thr = self._threshold(period)
            cam = self._buffers[CAMERA].newest
            if stream != CAMERA and cam is not None and stamp < cam - thr:
                # a side stream jumping back before the camera (a loop pass whose small
                # messages arrive first) waits up to 1 s for the camera's restart, so the
                # windows still due on the old timeline keep their readings
                confirm += round(1.0 / period)
        v = self._guards[stream].admit(buf.newest, stamp, item, thr, confirm,
                                       self.config.duplicate_tolerance)
        if v.duplicate:
            self._counters[f"{stream}/duplicate"] += 1
            return False
        if v.outliers:
            self._counters[f"{stream}/outlier_stamp"] += v.outliers
        if v.new_timeline == "back":
            if stream == CAMERA:
                self._restart(v.insert[0][0])
            else:  # the whole buffer is the old timeline (its stamps may overlap the new one)
                buf.clear()
                self._counters[f"{stream}/restart"] += 1
        elif v.new_timeline == "forward":
            self._counters[f"{stream}/jump_forward"] += 1
        if stream == CAMERA and not v.new_timeline and v.insert:
            self._count_missed(buf.newest, v.insert[-1][0])
        used = [self._insert(stream, s, it) for s, it in v.insert]
        return v.held or any(s == stamp and ok for (s, _), ok in zip(v.insert, used))

    def _count_missed(self, newest: float | None, stamp: float) -> None:
        """Count the camera frames missing between the newest stamp and a newer ``stamp`` on
        the same timeline (``camera/missed_frames``, in measured periods): frames lost before
        they reached the window (in transport, or a reader queue that overflowed), which
        ``frames_held`` only shows per window. Not before ``MISSED_AFTER`` frames: the median
        of one or two stamp gaps is no period. Lock held."""
        if newest is None or stamp <= newest or len(self._buffers[CAMERA]) < MISSED_AFTER:
            return
        missed = round((stamp - newest) / self._period()) - 1
        if missed > 0:
            self._counters["camera/missed_frames"] += missed

    def _insert(self, stream: str, stamp: float, item: Any) -> bool:
        if stream == CAMERA:
            if self._frame_shape is not None and item.shape != self._frame_shape:
                self._counters["camera/shape_change"] += 1
                self._restart(stamp, count=False)
            self._frame_shape = item.shape
        return self._buffers[stream].insert(stamp, item)

    def _threshold(self, period: float) -> float:
        return max(self.config.reset_threshold, 4.0 * period)

    def _restart(self, stamp: float, count: bool = True) -> None:
        """The camera timeline restarted at ``stamp``. Lock held."""
        cam = self._buffers[CAMERA]
        if count and len(cam) < self.config.outlier_confirm:
            # what is discarded is too short to have been a timeline: outliers (e.g. a first
            # frame stamped far in the future), not a restart
            self._counters["camera/outlier_stamp"] += len(cam)
            count = False
        thr = self._threshold(self._period())  # before the clear: the measured period
        cam.clear()
        for s in SIDE_STREAMS:
            # a side stream still on the old timeline is dropped; one that already jumped back
            # (it holds only messages near the new camera stamp) is kept
            buf = self._buffers[s]
            if buf.newest is not None and buf.newest > stamp + thr:
                buf.clear()
        self._last_emit = None
        if count:
            self._counters["restarts"] += 1

    # ---------------------------------------------------------------------- state
    def counters(self) -> dict[str, int]:
        """A copy of the drop/restart/emission counters (see the module docstring)."""
        with self._lock:
            return dict(self._counters)

    def buffered(self) -> dict[str, int]:
        """Entries currently held per stream."""
        with self._lock:
            return {s: len(b) for s, b in self._buffers.items()}

    def silence(self, now: float | None = None) -> dict[str, float | None]:
        """Seconds of stamp time since each stream's newest message (None: nothing buffered);
        ``now`` defaults to the newest stamp on any stream."""
        with self._lock:
            now = self._now(now)
            return {s: None if b.newest is None else now - b.newest
                    for s, b in self._buffers.items()}

    @property
    def period(self) -> float:
        with self._lock:
            return self._period()

    @property
    def tolerance(self) -> float:
        with self._lock:
            return self._tolerance(self._period())

    def _camera_capacity(self) -> int:
        """The camera buffer's size (``WindowConfig.camera_capacity``; 0: from the period)."""
        cfg = self.config
        if cfg.camera_capacity:
            return cfg.camera_capacity
        lag = math.ceil(cfg.max_lag / self._period() - 1e-3)  # frames newer than K still awaited
        return cfg.observe_frames + cfg.context_frames + lag + CAMERA_SLACK

    def _resize(self, stream: str, capacity: int) -> None:
        """A stream's buffer to ``capacity``, its oldest entries out (counted evicted). Lock held."""
        buf = self._buffers[stream]
        buf.capacity = capacity
        excess = max(0, len(buf) - capacity)
        if excess:
            del buf.stamps[:excess], buf.items[:excess]
            self._counters[f"{stream}/evicted"] += excess

    def _period(self) -> float:
        stamps = self._buffers[CAMERA].stamps
        if len(stamps) < 2:
            return self.config.nominal_period
        diffs = np.diff(np.asarray(stamps[-33:]))
        diffs = diffs[diffs > self.config.duplicate_tolerance]
        return float(np.median(diffs)) if diffs.size else self.config.nominal_period

    def _tolerance(self, period: float) -> float:
        tol = self.config.sync_tolerance
        return period / 2 if tol is None else tol

    def _now(self, now: float | None) -> float:
        if now is not None:
            return float(now)
        newest = [b.newest for b in self._buffers.values() if b.newest is not None]
        return max(newest) if newest else -math.inf

    # ---------------------------------------------------------------------- emission
    def poll(self, now: float | None = None, force: bool = False) -> ObservedWindow | None:
        """The newest complete window if one is due, else None (reason in ``waiting_for``).

        Args:
            now: current stamp time; None = the newest stamp seen on any stream. Pass the node's
                clock only when the header stamps use that clock.
            force: ignore ``prediction_period`` (still never re-emits a ``t_K``).
        """
        with self._lock:
            period = self._period()
            tol = self._tolerance(period)
            k = self._final_index(self._now(now))
            if k is None:
                return None
            t_k = self._buffers[CAMERA].stamps[k]
            if not self._due(t_k, period, force):
                self.waiting_for = "schedule"
                return None
            slots = self._slots(k, period)
            if slots is None:
                return None
            window = self._assemble(slots, period, tol)
            self._last_emit = t_k
            self._counters["windows_emitted"] += 1
            self.waiting_for = ""
            return window

    def _final_index(self, now: float) -> int | None:
        """Index of the newest camera frame whose slot is final. Lock held."""
        stamps = self._buffers[CAMERA].stamps
        if len(stamps) < self.config.observe_frames:
            self.waiting_for = "camera"
            return None
        newest = {s: self._buffers[s].newest for s in SIDE_STREAMS}
        for i in range(len(stamps) - 1, self.config.observe_frames - 2, -1):
            t = stamps[i]
            if now >= t + self.config.max_lag or all(
                n is not None and n >= t for n in newest.values()
            ):
                return i
        self.waiting_for = "inputs"
        return None

    def _due(self, t_k: float, period: float, force: bool) -> bool:
        if self._last_emit is None:
            return True
        if t_k <= self._last_emit + self.config.duplicate_tolerance:
            return False
        return force or t_k >= self._last_emit + self.config.prediction_period - period / 2

    def _slots(self, k: int, period: float) -> list[tuple[float, int, bool]] | None:
        """``observe_frames`` slots ending at frame ``k``, oldest first: (stamp, frame index,
        held). Walks back over the camera stamps, bridging short gaps. Lock held."""
        stamps = self._buffers[CAMERA].stamps
        want = self.config.observe_frames
        slots = [(stamps[k], k, False)]
        held = 0
        j = k
        while len(slots) < want:
            if j == 0:
                self.waiting_for = "camera"
                return None
            d = stamps[j] - stamps[j - 1]
            n = round(d / period)
            if n >= 2:
                held += n - 1
                if held > self.config.max_held_frames:
                    self.waiting_for = "gap"
                    return None
                slots += [(stamps[j] - m * d / n, j - 1, True) for m in range(1, n)]
            if n >= 1:  # n == 0: a frame within half a period of the newer one, skipped
                slots.append((stamps[j - 1], j - 1, False))
            j -= 1
        return slots[:want][::-1]

    def _assemble(self, slots: list[tuple[float, int, bool]], period: float,
                  tol: float) -> ObservedWindow:
        """Stack frames and align the side streams to the slot stamps. Lock held."""
        frames_buf = self._buffers[CAMERA].items
        stamps = np.array([s for s, _, _ in slots], dtype=np.float64)  # (T,)
        held = np.array([h for _, _, h in slots], dtype=bool)
        frames = np.stack([frames_buf[i] for _, i, _ in slots])  # (T, H, W, 3)
        t = len(slots)
        pressure = np.empty((t, 2, keys.GRID_SIZE, keys.GRID_SIZE), dtype=np.float32)
        p_missing = np.zeros((t, 2), dtype=bool)
        quality = np.zeros((t, 2), dtype=np.uint8)
        joints = np.full((t, 2, keys.NUM_JOINTS, 3), np.nan, dtype=np.float32)
        detected = np.zeros((t, 2), dtype=bool)
        j_missing = np.zeros((t, 2), dtype=bool)
        valid = np.zeros((t, 2), dtype=bool)
        for h, hand in enumerate(keys.HANDS):
            pbuf, jbuf = self._buffers[PRESSURE_STREAMS[hand]], self._buffers[JOINT_STREAMS[hand]]
            zero = np.where(self._onhand[hand], np.float32(0), np.float32(np.nan))
            for i, stamp in enumerate(stamps):
                grid, quality[i, h] = pbuf.nearest(stamp, tol) or (None, PressureQuality.MISSING)
                p_missing[i, h] = grid is None
                pressure[i, h] = zero if grid is None else grid
                item = jbuf.nearest(stamp, tol)
                if item is None and not jbuf.has_within(stamp, tol):
                    j_missing[i, h] = True
                elif item is not None:
                    joints[i, h], detected[i, h] = item, True
            joints[:, h], valid[:, h] = self._fill(jbuf, stamps, joints[:, h], detected[:, h],
                                                   period, tol)
            self._counters[f"pressure/{hand}/missing_slots"] += int(p_missing[:, h].sum())
            self._counters[f"joints/{hand}/missing_slots"] += int(j_missing[:, h].sum())
            filled = valid[:, h] & ~detected[:, h]
            self._counters[f"joints/{hand}/filled_slots"] += int(filled.sum())
        self._counters["frames_held"] += int(held.sum())
        return ObservedWindow(
            frames=frames, pressure=pressure, pressure_missing=p_missing, joints=joints,
            joints_valid=valid, joints_missing=j_missing, stamps=stamps, period=period,
            task=self._task, frames_held=held, joints_detected=detected, pressure_quality=quality,
            context=None if held[0] else self._context(slots[0][1], period),
        )

    def _context(self, j: int, period: float) -> tuple[np.ndarray, ...] | None:
        """Up to ``context_frames`` frames before buffer index ``j``, oldest first, walking back
        only while consecutive stamps are one period apart. Lock held."""
        buf = self._buffers[CAMERA]
        out = []
        while len(out) < self.config.context_frames and j > 0 and \
                round((buf.stamps[j] - buf.stamps[j - 1]) / period) == 1:
            j -= 1
            out.append(buf.items[j])
        return tuple(out[::-1]) if out else None  # references: a copy would stall the camera callback

    def _fill(self, jbuf: StampBuffer, stamps: np.ndarray, joints: np.ndarray, detected: np.ndarray,
              period: float, tol: float) -> tuple[np.ndarray, np.ndarray]:
        """Gap-fill one hand's (T, 21, 3) joints, optionally anchored on the last detection
        before the window. Never looks past the window end. Lock held."""
        max_gap = self.config.max_gap
        anchor = None
        if self.config.fill_from_history and not detected[0] and max_gap > 0:
            anchor = jbuf.last_matching(stamps[0] - tol, stamps[0] - (max_gap + 1.5) * period,
                                        lambda item: item is not None)
        if anchor is None:
            return fill_observed(joints, detected, max_gap)
        pre = max(1, round((stamps[0] - anchor[0]) / period))  # virtual frames before slot 0
        return fill_observed(joints, detected, max_gap, anchor=(pre, anchor[1]))

"""The planner message on ``dtwm/prediction``: one ``trajectory_msgs/JointTrajectory`` per
prediction.

Why this type. The contract asks for one atomic, standard-typed message, stamped ``t_K``, with
everything a planner needs. What a planner acts on is a short time series of a few named
quantities per hand (where each hand will be, whether it is in contact now, how likely it is to
release within the next chunks), keyed by the predicted frames' times. Options weighed:

- ``JointTrajectory`` (chosen): a header (stamp ``t_K``), named channels (``joint_names``),
  typed float64 values per point, and per-point ``time_from_start`` -- exactly the frame times
  ``t_K + i * period``. Readable by ``ros2 topic echo``, parsed in C++ or Python with no helper
  code (look a name up, index ``positions``), and small (~8 KB). Its per-point schema is fixed,
  so per-prediction scalars sit on point 0 and are NaN elsewhere (below).
- ``sensor_msgs/PointCloud2`` as a typed table (one row per frame, could even carry the pixels
  in a ``count = H*W*3`` field): self-describing and zero-copy into a numpy structured array,
  but unreadable in ``echo``, misleading to rviz, and 21 MB per message with pixels.
- ``DiagnosticArray`` / ``KeyValue``: strings only, untyped. ``std_msgs/Float32MultiArray``:
  no header, so no stamp. A stacked ``sensor_msgs/Image`` (height 36*H): pixels only.

The predicted pixels are not repeated here: frame i is published on ``dtwm/predicted_frames``
with stamp exactly ``header.stamp + points[i].time_from_start`` (both from
:func:`frame_offsets_ns`, integer nanoseconds), so a planner that wants pixels matches them by
stamp; everything derived from them that a planner needs is in this message.

Field by field:

- ``header.stamp``: ``t_K``, the stamp of the last observed frame. ``header.frame_id``: the
  camera optical frame (``C.CAMERA_FRAME_ID``); centroids are normalised image coordinates of
  that camera.
- ``points[0]``: ``time_from_start`` 0, the state at ``t_K`` and the per-prediction scalars.
  ``points[i]``, i = 1..N (N = ``predict_frames``, 36): predicted frame i, ``time_from_start``
  ``round(i * period)`` ns. ``velocities``, ``accelerations``, ``effort`` are empty.
- ``joint_names`` / ``positions`` (float64; NaN where a channel is not defined at that point or
  unknown). Per-prediction channels, defined on point 0 only:

  - ``period``: the observed camera frame period, seconds;
  - ``<hand>/release_probability``: probability in [0, 1] that the hand, in contact at ``t_K``,
    releases within predicted frames 1-16; ``<hand>/release_probability_chunk2``: frames 17-32;
  - ``<hand>/in_contact`` (1/0), ``<hand>/force`` (sum of pressure taxels),
    ``<hand>/force_trend`` (observed trend), ``<hand>/contact_area`` (share of taxels pressed):
    at ``t_K``, as in ``/diagnostics``;
  - ``<hand>/pressure_missing``, ``<hand>/joints_missing``: how many of the observed frames had
    no reading (a planner should trust the probabilities less when these are high);
  - ``<hand>/pressure_quality``: the worst pressure-quality code of the hand over the observed
    window (``dtwm_data.pressure_quality.PressureQuality``): 0 ok, 1 values clipped into [0, 1],
    2 NaN cells set to 0, 3 no reading for a frame, 4 a reading rejected (non-finite or out of
    range), 5 dead glove (every on-hand cell NaN). From 3 on, some observed frames carried no
    reading and were fed to the model as zeros: a planner should not act on ``in_contact`` = 0
    alone then;
  - ``<hand>/contact_known``: 1 when ``in_contact``, ``force``, ``force_trend`` and
    ``contact_area`` were measured; 0 when the contact state is unknown, and those four are
    then written as 0 (never NaN);
  - ``<hand>/release_model_missing``: 1 when the release predictor of chunk 1 or 2 could not be
    loaded with the checkpoint (the hand's diagnostics name the file and the reason), else 0;
  - the slip and release warning (``dtwm_data.slip_warning``), from the observed
    window: ``<hand>/slip_p_0.5s``, ``<hand>/slip_p_1.0s`` (probability in [0, 1] that the held
    object slips, i.e. moves relative to the hand, within 0.5 s / 1.0 s of ``t_K``),
    ``<hand>/release_p_0.5s``, ``<hand>/release_p_1.0s`` (that the hand lets go, a slip
    included, within 0.5 s / 1.0 s), ``<hand>/time_to_event_s`` (expected seconds from ``t_K``
    to the next let-go, given one within 2 s; read it with the probabilities). Unknown (no
    warning model in the checkpoint, a non-finite feature) or, for the time, no let-go expected
    at all: **-1**, as an unknown release probability.

  **Unknown release probability.** A release probability that is not known -- its chunk's
  predictor is missing or corrupt (``release_model_missing``), the predictor gave no valid
  value, or the contact state is unknown -- is written as **-1** (:data:`RELEASE_UNKNOWN`), a
  finite value outside [0, 1] that no threshold test passes; a hand not in contact at ``t_K``
  holds nothing it could release and has probability 0.

  Per-frame channels, defined on points 1..N (and on point 0 when the observed value is known):

  - ``<hand>/visible``: 1 when the hand is predicted visible in frame i, 0 when not;
  - ``<hand>/centroid_y``, ``<hand>/centroid_x``: its centroid, normalised to [0, 1]
    (row, column), NaN when not visible.

  ``<hand>`` is ``left`` or ``right``. Readers look channels up by name and keep unknown ones
  (:attr:`PlannerPrediction.extra`), so channels can be added without breaking them.

**Nothing non-finite.** Every *defined* value is finite: the per-prediction channels on point
0, the visibility on every point that has a track, a centroid wherever its hand is visible.
NaN appears only where the layout above says a channel has no value at a point (a
per-prediction channel on points 1..N, a centroid of a hand not visible, point 0's series when
the observed position is unknown), and +-inf nowhere. :func:`prediction_to_msg` checks the
assembled table and raises ``ValueError`` naming the channel and point otherwise, so such a
message is never published. :func:`msg_to_prediction` turns the wire's -1 and
``contact_known`` = 0 back into NaN (unknown) on the Python side.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from dtwm_data import keys

from . import contract as C
from .contact import WARNING_FIELDS, HandContact
from .types import (
    MessageError,
    MessageTypes,
    as_float64,
    make_header,
    ns_to_duration,
    sec_to_ns,
    stamp_to_ns,
    stamp_to_sec,
)

CH_PERIOD = "period"
RELEASE_UNKNOWN = -1.0
"""A release probability on the wire that is not known (see the module docstring)."""
WARNING_CHANNELS = dict(zip(C.DIAG_WARNING_KEYS, WARNING_FIELDS))
"""Slip warning channel (``<hand>/<name>``) -> its :class:`PlannerPrediction` field."""
HAND_SCALARS = (
    "release_probability", "release_probability_chunk2", "in_contact", "force", "force_trend",
    "contact_area", "pressure_missing", "joints_missing", "pressure_quality", "contact_known",
    "release_model_missing", *WARNING_CHANNELS,
)
CONTACT_FIELDS = ("in_contact", "force", "force_trend", "contact_area", "release_probability",
                  "release_probability_chunk2", *WARNING_FIELDS)
"""The :class:`HandContact` fields a prediction carries per hand (arrays of shape (2,))."""
HAND_SERIES = ("visible", "centroid_y", "centroid_x")
CHANNELS = (CH_PERIOD,) + tuple(
    f"{h}/{c}" for h in keys.HANDS for c in HAND_SCALARS + HAND_SERIES
)
"""``joint_names`` of the message, in this order."""


def frame_offsets_ns(period: float, n: int) -> np.ndarray:
    """(n,) int64 offsets of predicted frames 1..n from ``t_K``: ``round(i * period)`` ns."""
    return np.array([sec_to_ns(i * float(period)) for i in range(1, n + 1)], dtype=np.int64)


def predicted_frame_stamps_ns(t_k: Any, period: float, n: int = keys.PREDICT_FRAMES) -> np.ndarray:
    """(n,) int64 stamps of predicted frames 1..n (t_K as float seconds or Time-like): what
    the node stamps ``dtwm/predicted_frames`` with, equal to the planner message's times."""
    base = stamp_to_ns(t_k) if hasattr(t_k, "sec") else sec_to_ns(t_k)
    return base + frame_offsets_ns(period, n)


def _vec(value: Any, shape: tuple, dtype, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=dtype)
    if arr.shape != shape:
        raise ValueError(f"PlannerPrediction.{name} must have shape {shape}, got {arr.shape}")
    return arr


@dataclass
class PlannerPrediction:
    """Everything in one ``dtwm/prediction`` message (hands in ``keys.HANDS`` order)."""

    stamp: float
    """t_K, float seconds (the header stamp)."""
    period: float
    """Observed camera frame period, seconds; predicted frame i is at t_K + i * period."""
    release_probability: np.ndarray
    """(2,) float64 in [0, 1]: release within predicted frames 1-16 (NaN unknown)."""
    release_probability_chunk2: np.ndarray
    """(2,) float64 in [0, 1]: release within predicted frames 17-32 (NaN unknown)."""
    in_contact: np.ndarray
    """(2,) bool, at t_K."""
    force: np.ndarray
    """(2,) float64 sum of pressure taxels at t_K."""
    force_trend: np.ndarray
    """(2,) float64 observed force trend."""
    contact_area: np.ndarray
    """(2,) float64 share of taxels pressed at t_K."""
    num_frames: int = keys.PREDICT_FRAMES
    """N, the number of predicted frames."""
    visible: np.ndarray | None = None
    """(N, 2) bool predicted visibility per frame; None when the prediction has no hand track."""
    centroids: np.ndarray | None = None
    """(N, 2, 2) float64 normalised (y, x) per frame and hand, NaN where not visible; with
    ``visible``."""
    observed_visible: np.ndarray | None = None
    """(2,) bool visibility at t_K, or None when not known."""
    observed_centroids: np.ndarray | None = None
    """(2, 2) float64 normalised (y, x) at t_K, with ``observed_visible``."""
    pressure_missing: np.ndarray = field(default_factory=lambda: np.zeros(2, np.int64))
    """(2,) int observed frames without a pressure reading."""
    joints_missing: np.ndarray = field(default_factory=lambda: np.zeros(2, np.int64))
    """(2,) int observed frames without a joints message."""
    pressure_quality: np.ndarray = field(default_factory=lambda: np.zeros(2, np.int64))
    """(2,) int worst ``PressureQuality`` code of each hand over the observed window."""
    release_model_missing: np.ndarray = field(default_factory=lambda: np.zeros(2, bool))
    """(2,) bool: a chunk's release predictor did not load (its probability is unknown)."""
    slip_p_05: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    """(2,) float64 in [0, 1]: P(slip within 0.5 s) (``dtwm_data.slip_warning``; NaN unknown)."""
    slip_p_10: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    """(2,) P(slip within 1.0 s)."""
    release_p_05: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    """(2,) P(let-go, a slip included, within 0.5 s)."""
    release_p_10: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    """(2,) P(let-go within 1.0 s)."""
    time_to_event_s: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    """(2,) expected seconds to the next let-go given one within 2 s (NaN unknown / none)."""
    frame_id: str = C.CAMERA_FRAME_ID
    """Camera frame the centroids refer to."""
    frame_offsets_ns: np.ndarray | None = None
    """(N,) int64 offsets of the predicted frames from t_K; None = :func:`frame_offsets_ns`."""
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    """Channels outside this schema: name -> (N + 1,) float64 values per point."""

    def __post_init__(self):
        if not np.isfinite(self.stamp):
            raise ValueError(f"PlannerPrediction.stamp must be finite, got {self.stamp}")
        if not (np.isfinite(self.period) and self.period > 0):
            raise ValueError(f"PlannerPrediction.period must be > 0, got {self.period}")
        if int(self.num_frames) < 0:
            raise ValueError(f"PlannerPrediction.num_frames must be >= 0, got {self.num_frames}")
        n = self.num_frames = int(self.num_frames)
        for name in ("release_probability", "release_probability_chunk2"):
            p = _vec(getattr(self, name), (2,), np.float64, name)
            if ((p < 0) | (p > 1)).any():
                raise ValueError(f"PlannerPrediction.{name} must be in [0, 1] or NaN, got {p}")
            setattr(self, name, p)
        for name in WARNING_FIELDS:
            w = _vec(getattr(self, name), (2,), np.float64, name)
            hi = np.inf if name == "time_to_event_s" else 1.0
            if ((w < 0) | (w > hi)).any():
                raise ValueError(f"PlannerPrediction.{name} must be in [0, {hi}] or NaN, got {w}")
            setattr(self, name, w)
        self.in_contact = _vec(self.in_contact, (2,), bool, "in_contact")
        for name in ("force", "force_trend", "contact_area"):
            value = _vec(getattr(self, name), (2,), np.float64, name)
            if np.isinf(value).any():  # NaN means unknown; an infinite force is a fault
                raise ValueError(f"PlannerPrediction.{name} must be finite or NaN, got {value}")
            setattr(self, name, value)
        for name in ("pressure_missing", "joints_missing", "pressure_quality"):
            setattr(self, name, _vec(getattr(self, name), (2,), np.int64, name))
        self.release_model_missing = _vec(self.release_model_missing, (2,), bool,
                                          "release_model_missing")
        self._check_track(n)
        if self.frame_offsets_ns is None:
            self.frame_offsets_ns = frame_offsets_ns(self.period, n)
        self.frame_offsets_ns = _vec(self.frame_offsets_ns, (n,), np.int64, "frame_offsets_ns")
        self.extra = {k: _vec(v, (n + 1,), np.float64, f"extra[{k}]")
                      for k, v in self.extra.items()}

    def _check_track(self, n: int) -> None:
        if (self.visible is None) != (self.centroids is None):
            raise ValueError("PlannerPrediction.visible and .centroids go together")
        if self.visible is not None:
            self.visible = _vec(self.visible, (n, 2), bool, "visible")
            self.centroids = _vec(self.centroids, (n, 2, 2), np.float64, "centroids")
            self.centroids = np.where(self.visible[..., None], self.centroids, np.nan)
        if (self.observed_visible is None) != (self.observed_centroids is None):
            raise ValueError(
                "PlannerPrediction.observed_visible and .observed_centroids go together")
        if self.observed_visible is not None:
            self.observed_visible = _vec(self.observed_visible, (2,), bool, "observed_visible")
            obs = _vec(self.observed_centroids, (2, 2), np.float64, "observed_centroids")
            self.observed_centroids = np.where(self.observed_visible[:, None], obs, np.nan)

    @property
    def contact_known(self) -> np.ndarray:
        """(2,) bool: the hand's contact values at t_K were measured (NaN = unknown; an
        infinite value is no unknown but a fault, refused when the message is built)."""
        return ~(np.isnan(self.force) | np.isnan(self.force_trend) | np.isnan(self.contact_area))

    @property
    def stamp_ns(self) -> int:
        return sec_to_ns(self.stamp)

    @property
    def frame_stamps(self) -> np.ndarray:
        """(N,) float64 seconds of predicted frames 1..N."""
        return (self.stamp_ns + self.frame_offsets_ns) / 1e9

    def chunk_interval(self, chunk: int) -> tuple[float, float]:
        """(first, last) frame stamp, seconds, of release chunk 1 (frames 1-16) or 2 (17-32)."""
        first = (chunk - 1) * keys.RELEASE_CHUNK_FRAMES
        last = min(chunk * keys.RELEASE_CHUNK_FRAMES, self.num_frames) - 1
        if chunk not in (1, 2) or first >= self.num_frames:
            raise ValueError(f"no release chunk {chunk} in {self.num_frames} predicted frames")
        stamps = self.frame_stamps
        return float(stamps[first]), float(stamps[last])

    def contact(self, hand: str) -> HandContact:
        """The hand's contact record at ``t_K`` (the one the diagnostics report)."""
        h = keys.HANDS.index(hand)
        return HandContact(hand=hand, **{name: getattr(self, name)[h] for name in CONTACT_FIELDS})

    def releases(self, threshold: float = 0.5) -> list[tuple[str, int, float, float, float]]:
        """Hands in contact whose release probability reaches ``threshold``, earliest chunk
        first: ``(hand, chunk, probability, first_stamp, last_stamp)``."""
        out = []
        for chunk, probs in ((1, self.release_probability), (2, self.release_probability_chunk2)):
            if (chunk - 1) * keys.RELEASE_CHUNK_FRAMES >= self.num_frames:
                continue
            for h, hand in enumerate(keys.HANDS):
                if self.in_contact[h] and probs[h] >= threshold:
                    out.append((hand, chunk, float(probs[h]), *self.chunk_interval(chunk)))
        return out


# ---------------------------------------------------------------------------- building
def contact_fields(contacts: Sequence[HandContact]) -> dict[str, np.ndarray]:
    """:class:`PlannerPrediction`'s per-hand contact arrays from one record per hand (in
    ``keys.HANDS`` order); an unknown contact state is written as not in contact."""
    if [c.hand for c in contacts] != list(keys.HANDS):
        raise ValueError(f"one HandContact per hand in order {keys.HANDS} expected, got "
                         f"{[c.hand for c in contacts]}")
    out = {name: np.array([getattr(c, name) for c in contacts], dtype=np.float64)
           for name in CONTACT_FIELDS if name != "in_contact"}
    out["in_contact"] = np.array([bool(c.in_contact) for c in contacts])
    return out


def _point0(pred: PlannerPrediction, name: str) -> np.ndarray:
    """(2,) wire values of a per-hand channel on point 0: unknowns as documented, never NaN."""
    if name == "contact_known":
        return pred.contact_known.astype(np.float64)
    value = np.asarray(getattr(pred, WARNING_CHANNELS.get(name, name)), dtype=np.float64)
    if name.startswith("release_probability") or name in WARNING_CHANNELS:
        return np.where(np.isnan(value), RELEASE_UNKNOWN, value)
    if name in ("force", "force_trend", "contact_area"):
        return np.where(pred.contact_known, value, 0.0)
    return value


def _table(pred: PlannerPrediction) -> tuple[np.ndarray, np.ndarray]:
    """(N + 1, C) float64 positions, NaN where undefined, and the (N + 1, C) bool mask of the
    defined cells; C = CHANNELS + extra."""
    n = pred.num_frames
    names = CHANNELS + tuple(pred.extra)
    col = {name: i for i, name in enumerate(names)}
    table = np.full((n + 1, len(names)), np.nan)  # (points, channels)
    defined = np.zeros(table.shape, bool)
    table[0, col[CH_PERIOD]] = pred.period
    defined[0, col[CH_PERIOD]] = True
    for h, hand in enumerate(keys.HANDS):
        for name in HAND_SCALARS:
            table[0, col[f"{hand}/{name}"]] = _point0(pred, name)[h]
            defined[0, col[f"{hand}/{name}"]] = True
        c_vis, c_y, c_x = (col[f"{hand}/{c}"] for c in HAND_SERIES)
        if pred.visible is not None:
            table[1:, c_vis] = pred.visible[:, h]
            table[1:, c_y] = pred.centroids[:, h, 0]
            table[1:, c_x] = pred.centroids[:, h, 1]
            defined[1:, c_vis] = True
            defined[1:, c_y] = defined[1:, c_x] = pred.visible[:, h]
        if pred.observed_visible is not None:
            table[0, c_vis] = pred.observed_visible[h]
            table[0, c_y] = pred.observed_centroids[h, 0]
            table[0, c_x] = pred.observed_centroids[h, 1]
            defined[0, c_vis] = True
            defined[0, c_y] = defined[0, c_x] = pred.observed_visible[h]
    for name, values in pred.extra.items():
        table[:, col[name]] = values
        defined[:, col[name]] = ~np.isnan(values)  # outside the schema: NaN is its own "none"
    return table, defined


def check_finite(names: Sequence[str], table: np.ndarray, defined: np.ndarray) -> None:
    """Raise ``ValueError`` naming the first channel and point whose defined value is not
    finite, or any +-inf (module docstring: nothing non-finite reaches a planner)."""
    bad = (defined & ~np.isfinite(table)) | np.isinf(table)
    if bad.any():
        point, c = (int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"planner message refused: {names[c]} at point {point} is "
                         f"{table[point, c]} ({int(bad.sum())} non-finite value(s) in all)")


def prediction_to_msg(pred: PlannerPrediction, *, types: MessageTypes):
    """A :class:`PlannerPrediction` -> ``trajectory_msgs/JointTrajectory`` (layout above);
    ``ValueError`` when a defined value is not finite (:func:`check_finite`)."""
    table, defined = _table(pred)
    check_finite(CHANNELS + tuple(pred.extra), table, defined)
    empty = np.empty(0, dtype=np.float64)
    offsets = np.concatenate([[0], pred.frame_offsets_ns])  # (N + 1,) incl. point 0 at t_K
    points = [
        types.make(
            types.JointTrajectoryPoint,
            arrays={"positions": row, "velocities": empty, "accelerations": empty, "effort": empty},
            time_from_start=ns_to_duration(int(off), types),
        )
        for row, off in zip(table, offsets)
    ]
    return types.JointTrajectory(
        header=make_header(pred.stamp, pred.frame_id, types),
        joint_names=list(CHANNELS + tuple(pred.extra)),
        points=points,
    )


# ----------------------------------------------------------------------------- parsing
def _read_table(msg: Any) -> tuple[list[str], np.ndarray, np.ndarray]:
    names = [str(n) for n in msg.joint_names]
    missing = [c for c in CHANNELS if c not in names]
    if missing:
        raise MessageError("JointTrajectory.joint_names",
                           f"missing {', '.join(map(repr, missing))}")
    if len(set(names)) != len(names):
        raise MessageError("JointTrajectory.joint_names", "duplicate names")
    points = list(msg.points)
    if not points:
        raise MessageError("JointTrajectory.points", "empty (point 0 is the state at t_K)")
    rows, offsets = [], []
    for i, pt in enumerate(points):
        row = as_float64(pt.positions)
        if row.shape[0] != len(names):
            raise MessageError(f"JointTrajectory.points[{i}].positions",
                               f"length {row.shape[0]} != len(joint_names) = {len(names)}")
        rows.append(row)
        offsets.append(stamp_to_ns(pt.time_from_start))
    if offsets[0] != 0:
        raise MessageError("JointTrajectory.points[0].time_from_start",
                           f"{offsets[0]} ns != 0 (point 0 is t_K)")
    return names, np.stack(rows), np.asarray(offsets, dtype=np.int64)  # (N + 1, C), (N + 1,)


def msg_to_prediction(msg: Any) -> PlannerPrediction:
    """A ``dtwm/prediction`` JointTrajectory (either backend) -> :class:`PlannerPrediction`.

    Raises:
        MessageError: a required channel is missing, a point's positions have the wrong length,
            or point 0 is not at t_K.
    """
    names, table, offsets = _read_table(msg)
    col = {name: i for i, name in enumerate(names)}

    def scalars(name: str) -> np.ndarray:
        return np.array([table[0, col[f"{h}/{name}"]] for h in keys.HANDS])

    series = {c: np.stack([table[:, col[f"{h}/{c}"]] for h in keys.HANDS], axis=1)
              for c in HAND_SERIES}  # each (N + 1, 2)
    vis = series["visible"]
    yx = np.stack([series["centroid_y"], series["centroid_x"]], axis=2)  # (N + 1, 2, 2)
    has_track = vis.shape[0] > 1 and np.isfinite(vis[1:]).all()
    has_obs = bool(np.isfinite(vis[0]).all())
    contact = scalars("in_contact")
    known = scalars("contact_known") > 0.5

    def measured(name: str) -> np.ndarray:
        return np.where(known, scalars(name), np.nan)

    def probability(name: str) -> np.ndarray:
        p = scalars(name)
        return np.where(p < 0, np.nan, p)  # RELEASE_UNKNOWN -> unknown

    return PlannerPrediction(
        stamp=stamp_to_sec(msg.header.stamp),
        period=float(table[0, col[CH_PERIOD]]),
        release_probability=probability("release_probability"),
        release_probability_chunk2=probability("release_probability_chunk2"),
        in_contact=np.nan_to_num(contact) > 0.5,
        force=measured("force"),
        force_trend=measured("force_trend"),
        contact_area=measured("contact_area"),
        num_frames=table.shape[0] - 1,
        visible=vis[1:] > 0.5 if has_track else None,
        centroids=yx[1:] if has_track else None,
        observed_visible=vis[0] > 0.5 if has_obs else None,
        observed_centroids=yx[0] if has_obs else None,
        pressure_missing=np.nan_to_num(scalars("pressure_missing")).astype(np.int64),
        joints_missing=np.nan_to_num(scalars("joints_missing")).astype(np.int64),
        pressure_quality=np.nan_to_num(scalars("pressure_quality")).astype(np.int64),
        release_model_missing=scalars("release_model_missing") > 0.5,
        **{f: probability(ch) for ch, f in WARNING_CHANNELS.items()},
        frame_id=str(msg.header.frame_id),
        frame_offsets_ns=offsets[1:],
        extra={n: table[:, i].copy() for n, i in col.items() if n not in CHANNELS},
    )

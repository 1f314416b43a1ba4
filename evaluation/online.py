"""Online self-evaluation: keep each prediction until the frames it predicted arrive, then score.

ROS-free and single-threaded (the node runs it on a worker thread, ``dtwm_ros.self_evaluation``).
:class:`OnlineEvaluator` holds each published prediction (its frames, frame K, and the observed
skeleton at K) with the stamps of its predicted frames. Camera frames (``add_frame``) and hand
joints (``add_joints``) are matched to those stamps by ``header.stamp`` within the sync
tolerance; both are kept for the last ``history_frames`` camera frames, because a prediction
is published after its first predicted frames have arrived. Once every predicted frame has its
camera frame (and the joints streams have caught
up, or ``joints_grace_s`` passed), :meth:`OnlineEvaluator.poll` scores the model's frames and
frame K held, with the functions offline scoring uses (``dtwm_eval.online_scores``), at the
evaluation resolution (320 x 432, where the metric settings are defined): predictions and frame
K are upsampled bilinearly (``resize_frames``), camera frames reduced with area averaging, the
ground-truth hand locations are the skeleton render of the matched joints (as the clip cache
computes them).

Memory is bounded. At most ``max_pending`` predictions wait, for their frames or to be scored
(a new one pushes out the oldest; the worker takes one at a time, ``take_ready(limit=1)``);
a prediction is dropped when a camera frame later than its last predicted stamp arrives while
one of its frames is still missing (``missing_frames``), or when it has waited ``max_age_s`` of
wall time (the camera stopped: ``expired``), or, as ``time_jump``, when the camera's stamps jump
back (a bag on ``--loop``) while it waits or before it is published. Every drop is counted with
its reason. Predictions come in t_K order, so once one has taken its frames, history frames at
or before its t_K can serve no later one and are let go (at 320 x 432 a frame is 0.4 MB, the 4 s
history 50 MB).
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field
from typing import Callable, Iterable

import cv2
import numpy as np

from dtwm_data import keys
from dtwm_data.config_base import ConfigBase, above, at_least, check_fields

from .config import HandMetricConfig, TrackMetricConfig
from .online_scores import RunningFigures, Scored, forecast_scores_many, skill

DROP_REASONS = ("pending_cap", "missing_frames", "expired", "failed", "time_jump", "budget")
COST_EMA = 0.2
"""Weight of the newest scoring's CPU time in the running cost per prediction."""
JUMP_BACK_S = 1.0
"""A camera stamp this far before the newest one is a restart of stamp time (a looping bag, a
reset simulation clock): waiting predictions are dropped (``time_jump``) and the history and
running figures start over, since stamps no longer say what came after what."""


@dataclass
class SelfEvalConfig(ConfigBase):
    """Settings of the online self-evaluation."""

    max_pending: int = 4
    """Most predictions held besides the one being scored: waiting for their frames, or
    complete and waiting for the worker; a new one beyond it drops the oldest
    (``pending_cap``). Predictions 1 s apart with 1.2 s horizons wait 1-2 at a time (about
    1.7 s / period). Once complete each holds its 36 camera frames at 320 x 432, 14 MiB (some
    shared with the next): with 8, and every complete one handed to the worker at once, a
    worker behind a busy CPU held up to 92 MiB of frames (session 24's soak)."""
    cpu_share: float = 0.15
    """Most of one core the scoring may take, on average: a new prediction is taken only once
    the running CPU time per scored prediction (``note_cost``) divided by this has passed since
    the last one taken; the others are dropped on arrival (``budget``), before they hold a
    frame. The cost is measured where it is paid: a scoring took 0.27 CPU-s alone
    (``benchmarks/self_eval_scoring.py``) and 1.7 CPU-s of the worker's thread inside the node
    under a 30 Hz replay; scoring every prediction it could, a 60-minute soak's latency p90
    went from ~550 to 651 ms (session 26). At 0.15 this machine scores about one prediction in
    ten at a 1 s period. The running cost is ``score_cpu_ms`` in the status.
    1: no limit (a worker that falls behind sheds through ``max_pending``)."""
    max_age_s: float = 10.0
    """Wall-clock seconds after which a prediction still waiting is dropped (``expired``)."""
    window_s: float = 30.0
    """Running figures are over the predictions whose t_K lies within this many seconds of the
    newest scored one (stamp time)."""
    sync_tolerance: float | None = None
    """Most |stamp difference| (s) between a predicted frame's stamp and the camera frame (or
    joints) matched to it; None = half the prediction's frame period."""
    joints_grace_s: float = 0.5
    """Wall seconds to wait for the joints of the last predicted frame once every camera frame
    is in; after that, frames without joints score without a ground-truth hand location."""
    history_frames: int = 120
    """Recent camera frames kept to match from (4 s at 30 Hz, 50 MB at 320 x 432): a prediction
    is published after its first frames have arrived, so from window to publish it may take
    up to this span minus its horizon (2.8 s at 36 frames) and still be scored."""
    score_hw: tuple[int, int] = (keys.CACHE_H, keys.CACHE_W)
    """Resolution the scores are computed at (the evaluation protocol's)."""
    hand: HandMetricConfig = field(default_factory=HandMetricConfig)
    """Silhouette-IoU settings (``dtwm_eval.config``)."""
    track: TrackMetricConfig = field(default_factory=TrackMetricConfig)
    """Hand-position-error settings (``dtwm_eval.config``)."""

    def __post_init__(self):
        self.score_hw = tuple(self.score_hw)
        check_fields(self, {
            **at_least(self, 1, "max_pending"), **above(self, 0, "max_age_s", "window_s"),
            "cpu_share": (0 < self.cpu_share <= 1, "must be in (0, 1]"),
            "sync_tolerance": (self.sync_tolerance is None or float(self.sync_tolerance) > 0,
                               "must be > 0 or None"),
            **at_least(self, 0, "joints_grace_s"), **at_least(self, 1, "history_frames"),
            "score_hw": (len(self.score_hw) == 2 and min(self.score_hw) >= 8, "must be (H, W) >= 8"),
        })


RENDER_CHUNK = 6
"""Frames of skeleton render at a time: the render of all 36 at 320 x 432 and its colour masks
held 43 MiB at once, and the node's memory rose by that while it scored."""


def _centroids(joints: np.ndarray, valid: np.ndarray, cam, hw: tuple[int, int]):
    """``hand_centroids`` of the skeleton render of (T, 2, 21, 3) ``joints``, rendered
    ``RENDER_CHUNK`` frames at a time (each frame's centroids are its own)."""
    from dtwm_data.skeleton import hand_centroids, render_skeletons

    parts = [hand_centroids(render_skeletons(joints[i:i + RENDER_CHUNK],
                                             valid[i:i + RENDER_CHUNK], cam, out_hw=hw))
             for i in range(0, len(joints), RENDER_CHUNK)]
    return np.concatenate([c for c, _ in parts]), np.concatenate([v for _, v in parts])


@dataclass
class PendingPrediction:
    """A published prediction waiting for the frames it predicted."""

    t_k: float
    """Stamp of frame K, float seconds."""
    stamps_ns: np.ndarray
    """(N,) int64 stamps of the predicted frames (as published)."""
    frames: np.ndarray
    """(N, h, w, 3) uint8 predicted frames (model resolution)."""
    held: np.ndarray
    """(h', w', 3) uint8 frame K as the model saw it (the held-frame forecast)."""
    start_joints: np.ndarray
    """(2, 21, 3) observed joints at K (camera frame, metres)."""
    start_valid: np.ndarray
    """(2,) bool: the hand's joints at K are valid."""
    period: float
    """Observed frame period, seconds."""
    camera_hw: tuple[int, int] = (keys.CAMERA_H, keys.CAMERA_W)
    """Size of the camera images the joints were projected for (the intrinsics' image size)."""
    extra: dict[str, float] = field(default_factory=dict)
    """Figures published with the prediction (its sample spread), kept with its scores."""
    gt: list = field(default_factory=list)
    joints: np.ndarray | None = None
    joints_valid: np.ndarray | None = None
    gap: np.ndarray | None = None
    added_at: float = 0.0
    complete_at: float | None = None

    def __post_init__(self):
        n = len(self.stamps_ns)
        if len(self.frames) != n:
            raise ValueError(f"prediction at t_K={self.t_k}: {len(self.frames)} frames for "
                             f"{n} stamps")
        self.gt = [None] * n
        self.gap = np.full(n, np.inf)  # |stamp difference| of the matched camera frame
        self.joints = np.zeros((n, 2, keys.NUM_JOINTS, 3), np.float32)
        self.joints_valid = np.zeros((n, 2), bool)
        self._joint_gap = np.full((n, 2), np.inf)

    def slot(self, stamp_ns: int, tol_ns: float) -> int | None:
        """Index of the predicted frame whose stamp is nearest ``stamp_ns``, within ``tol_ns``."""
        if not self.stamps_ns[0] - tol_ns <= stamp_ns <= self.stamps_ns[-1] + tol_ns:
            return None
        i = int(np.argmin(np.abs(self.stamps_ns - stamp_ns)))
        return i if abs(int(self.stamps_ns[i]) - stamp_ns) <= tol_ns else None

    def set_joints(self, i: int, hand: int, gap: float, joints: np.ndarray | None) -> None:
        if gap < self._joint_gap[i, hand]:
            self._joint_gap[i, hand] = gap
            self.joints_valid[i, hand] = joints is not None
            if joints is not None:
                self.joints[i, hand] = joints

    @property
    def complete(self) -> bool:
        return all(g is not None for g in self.gt)


class OnlineEvaluator:
    """See the module docstring. ``clock``: wall time (``time.monotonic``) for ages.

    Not thread-safe by itself: ``dtwm_ros.self_evaluation`` reduces each camera frame
    (:meth:`reduce`) outside its lock and calls :meth:`store`, the other ``add_*`` methods and
    :meth:`take_ready` under it, and :meth:`score` outside it."""

    def __init__(self, cfg: SelfEvalConfig | None = None,
                 clock: Callable[[], float] = time.monotonic):
        self.cfg = cfg or SelfEvalConfig()
        self.clock = clock
        self.pending: list[PendingPrediction] = []
        self.running = RunningFigures(self.cfg.window_s)
        self.dropped = {r: 0 for r in DROP_REASONS}
        self.last_drop: str = ""
        self.scored = self.frames_matched = 0
        self.cost_s = 0.0  # running CPU seconds per scored prediction (note_cost)
        self._next_admit = -np.inf  # clock time from which a new prediction is taken
        self.last: Scored | None = None
        # Recent camera frames (reduced to score_hw) and joints: a prediction is published
        # after the first of its frames have arrived, so they are matched from here.
        self._frames: deque = deque(maxlen=self.cfg.history_frames)
        self._joints = {h: deque(maxlen=2 * self.cfg.history_frames) for h in keys.HANDS}
        self._newest_frame = -np.inf
        self._floor_ns = -np.inf  # t_K of the newest prediction: no later one needs frames before it

    # ------------------------------------------------------------------------ input
    def _tol_ns(self, p: PendingPrediction) -> float:
        tol = self.cfg.sync_tolerance if self.cfg.sync_tolerance else p.period / 2.0
        return tol * 1e9

    def add_prediction(self, p: PendingPrediction) -> None:
        """A published prediction, matched at once to the frames and joints already here (it
        is published after its first frames arrived); later ones are matched as they come."""
        p.added_at = self.clock()
        if np.isfinite(self._newest_frame) and p.t_k > self._newest_frame + JUMP_BACK_S:
            # predicted before the stamps jumped back and published after (a loop pass of a
            # bag): its t_K would let go of the new timeline's frames as already matched, and
            # every prediction until the new stamps passed it lost them (``missing_frames``)
            self.count_drop("time_jump", f"prediction at t_K={p.t_k:.3f} is from before the "
                            f"camera stamps jumped back to {self._newest_frame:.3f} s")
            return
        # taken or skipped, no later prediction needs the frames at or before its t_K
        self._floor_ns = max(self._floor_ns, round(p.t_k * 1e9))
        if self.cfg.cpu_share < 1 and p.added_at < self._next_admit:
            self.count_drop("budget", f"prediction at t_K={p.t_k:.3f} skipped: scoring takes "
                            f"{self.cost_s:.2f} CPU-s each, at most {self.cfg.cpu_share:.0%} of "
                            "a core (self_evaluation_cpu_share)")
            return
        self._next_admit = p.added_at + self.cost_s / self.cfg.cpu_share
        while len(self.pending) >= self.cfg.max_pending:
            self._drop(self.pending[0], "pending_cap",
                       f"more than {self.cfg.max_pending} predictions waiting")
        self._match(p)
        self.pending.append(p)

    def add_frame(self, stamp: float, rgb: np.ndarray) -> None:
        """A camera frame (RGB uint8, any size), reduced and stored at once."""
        self.store(stamp, self.reduce(rgb))

    def reduce(self, rgb: np.ndarray) -> np.ndarray:
        """A camera frame reduced to ``score_hw`` by area averaging (no state changes)."""
        h, w = self.cfg.score_hw
        return cv2.resize(np.asarray(rgb), (w, h), interpolation=cv2.INTER_AREA)

    def store(self, stamp: float, frame: np.ndarray) -> None:
        """A reduced frame, matched to the waiting predictions at once and kept in the history
        for those not yet published."""
        if stamp < self._newest_frame - JUMP_BACK_S:
            self._restart(stamp)
        stamp_ns = int(round(stamp * 1e9))
        self._frames.append((stamp_ns, frame))
        self._newest_frame = max(self._newest_frame, stamp)
        for p in self.pending:
            self._offer_frame(p, stamp_ns, frame)
        self._prune()  # a frame at or before the floor arrived late: offered, not kept

    def add_joints(self, hand: str, stamp: float, joints: np.ndarray | None) -> None:
        """A hand's joints (21, 3), or None for "not detected"; matched as :meth:`store`."""
        stamp_ns = int(round(stamp * 1e9))
        self._joints[hand].append((stamp_ns, joints))
        h = keys.HANDS.index(hand)
        for p in self.pending:
            self._offer_joints(p, h, stamp_ns, joints)

    # --------------------------------------------------------------------- matching
    # Frames are matched as they arrive, not when the worker next looks: matched then from the
    # 4 s history, they could leave it while the worker waited on predictions and scored at the
    # lowest priority. 46 % of a 60-minute soak's predictions were dropped as
    # ``missing_frames``; in 3-minute soaks with every camera frame delivered, matching on
    # arrival took them from 87 to 40 (session 25).
    def _offer_frame(self, p: PendingPrediction, stamp_ns: int, rgb: np.ndarray) -> None:
        i = p.slot(stamp_ns, self._tol_ns(p))
        if i is None:
            return
        gap = abs(int(p.stamps_ns[i]) - stamp_ns)
        if gap < p.gap[i]:  # the nearest frame to the predicted stamp wins
            if p.gt[i] is None:
                self.frames_matched += 1
            p.gt[i], p.gap[i] = rgb, gap

    def _offer_joints(self, p: PendingPrediction, h: int, stamp_ns: int, joints) -> None:
        i = p.slot(stamp_ns, self._tol_ns(p))
        if i is not None:
            p.set_joints(i, h, abs(int(p.stamps_ns[i]) - stamp_ns), joints)

    def _match(self, p: PendingPrediction) -> None:
        """Fill a new prediction's slots from the recent frames and joints."""
        for stamp_ns, rgb in self._frames:
            self._offer_frame(p, stamp_ns, rgb)
        for h, hand in enumerate(keys.HANDS):
            for stamp_ns, joints in self._joints[hand]:
                self._offer_joints(p, h, stamp_ns, joints)

    def _joints_caught_up(self, p: PendingPrediction) -> bool:
        last = int(p.stamps_ns[-1]) - self._tol_ns(p)
        return all(q and q[-1][0] >= last for q in self._joints.values())

    def take_ready(self, limit: int | None = None) -> list[PendingPrediction]:
        """Drop what cannot complete, and hand out (and forget) the predictions whose
        frames are all in, oldest first, at most ``limit``; score them with :meth:`score`.
        Those beyond ``limit`` stay pending, under ``max_pending``: a worker that falls behind
        sheds the oldest instead of holding every complete one."""
        now, ready = self.clock(), []
        for p in list(self.pending):
            if p.complete:
                p.complete_at = now if p.complete_at is None else p.complete_at
                if limit is not None and len(ready) >= limit:
                    continue
                if self._joints_caught_up(p) or now - p.complete_at >= self.cfg.joints_grace_s:
                    self.pending.remove(p)
                    ready.append(p)
            elif self._newest_frame * 1e9 > int(p.stamps_ns[-1]) + self._tol_ns(p):
                missing = sum(g is None for g in p.gt)
                self._drop(p, "missing_frames", f"{missing} of {len(p.gt)} predicted frames "
                           f"never arrived on the camera (t_K={p.t_k:.3f})")
            elif now - p.added_at > self.cfg.max_age_s:
                self._drop(p, "expired", f"prediction at t_K={p.t_k:.3f} waited more than "
                           f"{self.cfg.max_age_s:g} s for its frames")
        self._prune()
        return ready

    def started(self, t_k: float) -> None:
        """A prediction from ``t_k`` is under way: it and every later one predict from a later
        frame, and the waiting ones matched theirs on arrival, so the history lets go of the
        frames at or before ``t_k`` now. Left to ``add_prediction`` at publishing, they were
        kept through each prediction and every window dropped behind it: up to 108 frames of
        the history (~22 MiB at the scoring size) in a 30 Hz replay (session 29). A t_K from
        before the stamps jumped back is ignored, as ``add_prediction`` drops its prediction."""
        if np.isfinite(self._newest_frame) and t_k > self._newest_frame + JUMP_BACK_S:
            return
        self._floor_ns = max(self._floor_ns, round(t_k * 1e9))
        self._prune()

    def _prune(self) -> None:
        while self._frames and self._frames[0][0] <= self._floor_ns:  # every waiting one matched
            self._frames.popleft()

    def note_cost(self, cpu_s: float) -> None:
        """The CPU seconds one scoring took (the worker's thread time): the budget's measure."""
        self.cost_s = cpu_s if self.cost_s == 0 else (  # the first measurement starts it
            (1 - COST_EMA) * self.cost_s + COST_EMA * cpu_s)

    def record(self, item: Scored) -> None:
        """Count a scored prediction into the running figures."""
        self.running.add(item)
        self.scored += 1
        self.last = item

    def poll(self) -> list[Scored]:
        """:meth:`take_ready`, :meth:`score` and :meth:`record` in one (single-threaded use)."""
        out = []
        for p in self.take_ready():
            item = self.score_or_count(p)
            if item is not None:
                self.record(item)
                out.append(item)
        return out

    def score_or_count(self, p: PendingPrediction) -> Scored | None:
        """:meth:`score`, or None with the failure counted (a bad frame must not stop the
        node)."""
        try:
            return self.score(p)
        except (ValueError, cv2.error) as err:
            self.count_drop("failed", f"scoring t_K={p.t_k:.3f} failed: {err}")
            return None

    def score(self, p: PendingPrediction) -> Scored:
        """The model's and the held frame's scores of a complete prediction (no state
        changes: safe outside the caller's lock)."""
        from dtwm_data.skeleton import Pinhole
        from dtwm_data.video_io import resize_frames

        hw = self.cfg.score_hw
        gt = np.stack(p.gt)
        cam = Pinhole.wilor_default(p.camera_hw[1], p.camera_hw[0])
        cen, ok = _centroids(p.joints, p.joints_valid, cam, hw)
        start, start_ok = _centroids(p.start_joints[None], p.start_valid[None], cam, hw)
        pred = resize_frames(p.frames, hw, "bilinear")
        # frame K for every predicted frame as a read-only view: one frame's memory, not N
        held = np.broadcast_to(resize_frames(p.held[None], hw, "bilinear"), gt.shape)
        args = (gt, cen, ok, start[0], start_ok[0], self.cfg.hand, self.cfg.track)
        model, hold = forecast_scores_many([pred, held], *args)
        return Scored(t_k=p.t_k, model=model, held=hold, skill=skill(model, hold),
                      extra=dict(p.extra),
                      hands_located=np.concatenate([p.start_valid[None], p.joints_valid]))

    # ------------------------------------------------------------------- bookkeeping
    def _drop(self, p: PendingPrediction, reason: str, message: str) -> None:
        self.pending.remove(p)
        self.count_drop(reason, message)

    def count_drop(self, reason: str, message: str) -> None:
        """Count a prediction given up for ``reason`` (one of :data:`DROP_REASONS`)."""
        self.dropped[reason] += 1
        self.last_drop = message

    def _restart(self, stamp: float) -> None:
        for p in list(self.pending):
            self._drop(p, "time_jump", f"camera stamps jumped back from "
                       f"{self._newest_frame:.3f} to {stamp:.3f} s: evaluation restarted")
        self.running.clear()
        self._frames.clear()
        self._newest_frame = -np.inf
        self._floor_ns = -np.inf

    def reset(self) -> None:
        """Forget waiting predictions and running figures (the model was unloaded)."""
        self.pending.clear()
        self.running.clear()
        self._frames.clear()
        self._newest_frame = -np.inf
        self._floor_ns = -np.inf
        self.last = None

    def frames_held_bytes(self, taken: Iterable[PendingPrediction] = ()) -> int:
        """Bytes of the frames held: the history, and each waiting prediction's frames, frame K
        and matched camera frames (each array once: a matched frame is also in the history),
        with those of ``taken`` (predictions taken to score and not yet scored)."""
        held = {id(f): f.nbytes for _, f in self._frames}
        for p in (*self.pending, *taken):
            for a in (p.frames, p.held, *(g for g in p.gt if g is not None)):
                held[id(a)] = a.nbytes
        return sum(held.values())

    def counters(self, taken: Iterable[PendingPrediction] = ()) -> dict[str, int]:
        """The status's counters; ``taken`` as in :meth:`frames_held_bytes`."""
        return {"scored": self.scored, "pending": len(self.pending),
                "frames_matched": self.frames_matched, "history_frames": len(self._frames),
                "frames_held_mib": round(self.frames_held_bytes(taken) / 2**20),
                "score_cpu_ms": round(1e3 * self.cost_s),
                **{f"dropped/{k}": v for k, v in self.dropped.items()}}

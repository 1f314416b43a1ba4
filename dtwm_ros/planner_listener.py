"""``ros2 run dtwm_ros planner_listener``: a small downstream example.

Subscribes to ``dtwm/prediction`` and prints, per prediction, what a planner would act on:
which hand is in contact, how likely it is to let go and when, and where each hand is
predicted to be at the end of the prediction, and logs the slip and let-go warning
with hysteresis (:class:`SlipWarningMonitor`: "slip likely on the left hand in ~0.3 s", then
"... cleared"). From ``dtwm/self_evaluation`` it adds how good
the predictions currently are (the running skill against holding frame K, positive = model
better) and warns when the model is currently worse than holding the frame.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from trajectory_msgs.msg import JointTrajectory

from dtwm_data import keys
from dtwm_data.config_base import ConfigBase, check_fields, within
from dtwm_data.pressure_quality import PressureQuality
from dtwm_eval.online_scores import GATE_METRICS
from dtwm_msg_adapters import contract as C
from dtwm_msg_adapters.diagnostics import read_diagnostics
from dtwm_msg_adapters.prediction import PlannerPrediction, msg_to_prediction
from dtwm_msg_adapters.self_evaluation import SelfEvaluationReading, find_self_evaluation
from dtwm_msg_adapters.types import MessageError

from .spin import spin_node


def _probability(p: float) -> str:
    return "unknown" if np.isnan(p) else f"{p:.2f}"


# ------------------------------------------------------------- slip / release warning
@dataclass
class LatchConfig(ConfigBase):
    """Hysteresis of one warning: raise above ``raise_at``, clear below ``clear_at`` once it has
    been up ``min_hold_s``, so a probability hovering at the threshold does not flicker."""

    raise_at: float = 0.5
    """Operating threshold: the warning is raised when the probability reaches it (use the
    checkpoint's ``thresholds`` in ``slip_warning.json`` for its fitted operating point)."""
    clear_at: float = 0.3
    """The warning clears when the probability falls below this (< ``raise_at``)."""
    min_hold_s: float = 0.3
    """A raised warning stays up at least this long (t_K seconds), whatever the probability."""

    def __post_init__(self):
        check_fields(self, {**within(self, 0, 1, "raise_at", "clear_at"),
                            "clear_at": (self.clear_at < self.raise_at, "must be < raise_at"),
                            "min_hold_s": (self.min_hold_s >= 0, "must be >= 0")})


class WarningLatch:
    """One hand's warning of one event kind, with hysteresis (:class:`LatchConfig`). ROS-free."""

    def __init__(self, config: LatchConfig):
        self.config = config
        self.raised_at: float | None = None

    @property
    def raised(self) -> bool:
        return self.raised_at is not None

    def update(self, t: float, p: float) -> str | None:
        """Feed the probability at stamp ``t`` (s); returns "raised", "cleared" or None. An
        unknown probability (NaN) changes nothing: no information is no all-clear."""
        if np.isnan(p):
            return None
        if not self.raised and p >= self.config.raise_at:
            self.raised_at = t
            return "raised"
        if self.raised and p < self.config.clear_at and t - self.raised_at >= self.config.min_hold_s:
            self.raised_at = None
            return "cleared"
        return None


WARNED = (("slip", "slip_p_05", "slip"), ("release", "release_p_05", "let-go"))
"""(kind, PlannerPrediction field read, word in the log) of each latched warning (0.5 s)."""


class SlipWarningMonitor:
    """Latches the 0.5 s slip and let-go warnings of both hands; :meth:`update` returns the log
    lines of what changed, e.g. "slip likely on the left hand in ~0.3 s (p=0.82)"."""

    def __init__(self, configs: dict[str, LatchConfig] | None = None):
        configs = configs or {}
        self.latches = {(hand, kind): WarningLatch(configs.get(kind, LatchConfig()))
                        for hand in keys.HANDS for kind, _, _ in WARNED}

    def update(self, pred: PlannerPrediction) -> list[tuple[str, str]]:
        """(level "warning" / "info", line) per raised or cleared warning of ``pred``."""
        out = []
        for h, hand in enumerate(keys.HANDS):
            tte = float(pred.time_to_event_s[h])
            for kind, name, word in WARNED:
                p = float(getattr(pred, name)[h])
                change = self.latches[(hand, kind)].update(pred.stamp, p)
                if change == "raised":
                    when = f"in ~{tte:.1f} s" if np.isfinite(tte) else "within 0.5 s"
                    out.append(("warning", f"{word} likely on the {hand} hand {when} (p={p:.2f})"))
                elif change == "cleared":
                    out.append(("info", f"{word} warning on the {hand} hand cleared (p={p:.2f})"))
        return out


def describe(pred: PlannerPrediction, threshold: float = 0.5) -> str:
    """One human-readable paragraph of what a planner would act on."""
    lines = [f"prediction at t_K={pred.stamp:.3f}s, {pred.num_frames} frames "
             f"({pred.num_frames * pred.period:.2f}s ahead)"]
    for h, hand in enumerate(keys.HANDS):
        c = pred.contact(hand)  # the record /diagnostics reports for this hand
        if not pred.contact_known[h]:
            state = "contact unknown (no usable pressure reading)"
        elif c.in_contact:
            state = (f"in contact (force {c.force:.2f}, area {c.contact_area:.0%}, "
                     f"trend {c.force_trend:+.2f}); P(release) next 16 frames "
                     f"{_probability(c.release_probability)}, frames 17-32 "
                     f"{_probability(c.release_probability_chunk2)}")
            if np.isfinite(c.release_p_05):
                state += (f"; P(slip) 0.5 s {_probability(c.slip_p_05)}, 1 s "
                          f"{_probability(c.slip_p_10)}; P(let-go) 0.5 s "
                          f"{_probability(c.release_p_05)}, 1 s {_probability(c.release_p_10)}")
                if np.isfinite(c.time_to_event_s):
                    state += f", expected in ~{c.time_to_event_s:.1f} s"
        else:
            state = "not in contact"
        quality = PressureQuality(int(pred.pressure_quality[h]))
        if quality != PressureQuality.OK:
            state += f" [pressure: {quality.label}]"
        if pred.release_model_missing[h]:
            state += " [release model missing]"
        where = ""
        if pred.visible is not None and pred.visible[:, h].any():
            last = np.flatnonzero(pred.visible[:, h])[-1]
            y, x = pred.centroids[last, h]
            where = f"; predicted at (x={x:.2f}, y={y:.2f}) in frame {last + 1}"
        lines.append(f"  {hand}: {state}{where}")
    for hand, chunk, p, t0, t1 in pred.releases(threshold):
        lines.append(f"  ACT: {hand} hand likely to release (p={p:.2f}) between "
                     f"t={t0:.3f}s and t={t1:.3f}s (chunk {chunk})")
    return "\n".join(lines)


def currently_worse(reading: SelfEvaluationReading, min_n: int = 3) -> list[str]:
    """Gate metrics whose running skill is negative over at least ``min_n`` predictions."""
    return [m for m in GATE_METRICS
            if reading.count(f"recent/n/{m}") >= min_n and reading.recent(m) < 0]


def describe_skill(reading: SelfEvaluationReading, min_n: int = 3) -> str:
    """The running skill of the gate metrics, and a WARNING line when the model is currently
    worse than holding frame K on any of them (over at least ``min_n`` predictions)."""
    parts = []
    for m in GATE_METRICS:
        skill, n = reading.recent(m), reading.count(f"recent/n/{m}")
        parts.append(f"{m} not scored yet" if n == 0 or np.isnan(skill) else
                     f"{m} {skill:+.2f} (beat held {reading.recent(m, 'beat'):.0%} of {n})")
    lines = [f"  self-evaluation, last {reading.count('window_s')} s (skill = model - held "
             f"frame, + = model better): " + "; ".join(parts)]
    worse = currently_worse(reading, min_n)
    if worse:
        lines.append(f"  WARNING: model currently worse than holding frame K on "
                     f"{', '.join(worse)}: fall back")
    return "\n".join(lines)


class PlannerListener(Node):
    def __init__(self, threshold: float, latch: LatchConfig | None = None):
        super().__init__("dtwm_planner_listener")
        self.threshold = threshold
        self.monitor = SlipWarningMonitor({kind: latch or LatchConfig() for kind, _, _ in WARNED})
        self.received = 0
        self.skill: SelfEvaluationReading | None = None
        self.create_subscription(JointTrajectory, C.TOPIC_PREDICTION, self._on_prediction, 10)
        self.create_subscription(DiagnosticArray, C.TOPIC_SELF_EVALUATION, self._on_skill, 10)

    def _on_skill(self, msg: DiagnosticArray) -> None:
        reading = find_self_evaluation(read_diagnostics(msg))
        if reading is not None:
            self.skill = reading

    def _on_prediction(self, msg: JointTrajectory) -> None:
        try:
            pred = msg_to_prediction(msg)
        except (MessageError, ValueError) as err:
            self.get_logger().warning(f"{C.TOPIC_PREDICTION}: unreadable prediction: {err}")
            return
        self.received += 1
        for level, line in self.monitor.update(pred):
            getattr(self.get_logger(), level)(line)
        text = describe(pred, self.threshold)
        if self.skill is not None:
            try:
                text += "\n" + describe_skill(self.skill)
                worse = currently_worse(self.skill)
                if worse:
                    self.get_logger().warning(
                        f"model currently worse than holding frame K on {', '.join(worse)}")
            except MessageError as err:
                self.get_logger().warning(f"{C.TOPIC_SELF_EVALUATION}: unreadable: {err}")
        print(text, flush=True)


def main(args: list[str] | None = None) -> int:
    argv = list(sys.argv if args is None else args)
    parser = argparse.ArgumentParser(prog="planner_listener", description=__doc__.split("\n\n")[1])
    parser.add_argument("--threshold", type=float, default=0.5,
                        help="release probability at which to flag an action (default 0.5)")
    d = LatchConfig()
    parser.add_argument("--warn-at", type=float, default=d.raise_at,
                        help="slip / let-go probability (0.5 s) raising a warning")
    parser.add_argument("--clear-at", type=float, default=d.clear_at,
                        help="probability below which a raised warning clears")
    parser.add_argument("--hold", type=float, default=d.min_hold_s,
                        help="seconds a raised warning stays up at least")
    user_args = rclpy.utilities.remove_ros_args(argv)[1:]
    opts = parser.parse_args(user_args)
    try:
        latch = LatchConfig(opts.warn_at, opts.clear_at, opts.hold)
    except ValueError as err:
        parser.error(str(err))
    return spin_node(argv, lambda: PlannerListener(opts.threshold, latch))


if __name__ == "__main__":
    sys.exit(main())

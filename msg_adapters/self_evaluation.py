"""The ``<node>: self_evaluation`` status (an extension of the contract) and its reader.

One ``diagnostic_msgs/DiagnosticStatus`` says how good the predictions currently are, scored
against the camera frames that followed them (``dtwm_eval.online``). It goes into every
``/diagnostics`` array (1 Hz and per prediction, as the contract's statuses) and, stamped
``t_K`` of the prediction just scored, alone in a ``DiagnosticArray`` on
``dtwm/self_evaluation`` for planners. Keys (``<m>`` is ``psnr``, ``ssim``, or per hand
``left/hand_iou``, ``left/hand_track_px``, ``right/...``):

- ``last/t_K`` (s), ``last/model/<m>``, ``last/held/<m>``, ``last/skill/<m>``: the newest
  scored prediction, the held frame K, and their difference, **positive = model better**
  (``model - held``; ``held - model`` for ``hand_track_px``, an error in pixels at 320 x 432);
  ``last/spread/pixel``, ``last/spread/<hand>/position_px`` when the node draws several samples;
  ``last/world_model``: which parts of the world model made that prediction (``full``,
  ``motion`` or ``held``: the node's ``world_model`` parameter when it ran);
- ``recent/model/<m>``, ``recent/held/<m>``, ``recent/skill/<m>``, ``recent/beat/<m>`` (share
  of predictions where the model beat the held frame, a tie is no win), ``recent/n/<m>``:
  over the predictions of the last ``window_s`` seconds of stamp time;
- ``scored``, ``pending``, ``frames_matched``, ``dropped/<reason>`` (``pending_cap``,
  ``missing_frames``, ``expired``, ``failed``, ``time_jump``, ``budget``), ``window_s``,
  ``score_cpu_ms`` (the running CPU time of one scoring);
- ``history_frames`` (camera frames kept to match from) and ``frames_held_mib`` (the memory of
  every frame it holds: that history, and each waiting prediction's frames and matched camera
  frames): what the self-evaluation costs the node's memory at that moment.

Unknown values are ``nan``. Level WARN while a gate metric's running skill is negative
(``dtwm_eval.online_scores.GATE_METRICS``, over at least 3 predictions), with the metrics named;
else OK. ``hardware_id`` is the predictor's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from . import contract as C
from .diagnostics import StatusReading, _status
from .types import MessageError

WHO = ("model", "held", "skill")
FIGURES = ("model", "held", "skill", "beat", "n")


def status_values(*, counters: Mapping[str, int], last, summary: Mapping[str, Any],
                  metrics: Sequence[str], window_s: float) -> dict[str, Any]:
    """The key/values: ``last`` has ``t_k`` and ``model``/``held``/``skill``/``extra`` dicts
    (or is None), ``summary`` maps a metric to an object with :data:`FIGURES` attributes."""
    values: dict[str, Any] = {k: int(v) for k, v in counters.items()}
    values["window_s"] = float(window_s)
    # stamps need all their digits, not the 6 significant ones of a float value
    values["last/t_K"] = None if last is None else f"{float(last.t_k):.9f}"
    for m in metrics:
        for who in WHO:
            values[f"last/{who}/{m}"] = None if last is None else getattr(last, who).get(m)
    for key, v in ({} if last is None else last.extra).items():
        values[f"last/{key}"] = v
    for m in metrics:
        fig = summary.get(m)
        for name in FIGURES:
            value = None if fig is None else getattr(fig, name)
            values[f"recent/{name}/{m}"] = (0 if value is None else value) if name == "n" \
                else value
    return values


def self_evaluation_status(node_fqn: str, *, types, values: Mapping[str, Any],
                           worse: Sequence[str] = (), message: str = ""):
    """The status; ``worse``: gate metrics whose running skill is negative (-> WARN)."""
    if worse:
        parts = [f"{m} skill {float(values[f'recent/skill/{m}']):+.3g} "
                 f"(n={int(values[f'recent/n/{m}'])})" for m in worse]
        text = (f"model worse than holding frame K over the last {values['window_s']:g} s: "
                + ", ".join(parts))
    else:
        text = message or "ok"
    return _status(types, C.status_name(node_fqn, C.DIAG_TASK_SELF_EVAL),
                   "warn" if worse else "ok", text, C.PREDICTOR_HARDWARE_ID, values)


@dataclass(frozen=True)
class SelfEvaluationReading:
    """A decoded ``self_evaluation`` status (from ``read_diagnostics``)."""

    status: StatusReading

    def _number(self, key: str) -> float:
        text = self.status.values.get(key)
        if text is None:
            raise MessageError(f"DiagnosticStatus[{self.status.name}].values", f"no key {key!r}")
        try:
            return float(text)
        except ValueError:
            raise MessageError(f"DiagnosticStatus[{self.status.name}].values[{key}]",
                               f"not a number: {text!r}") from None

    def recent(self, metric: str, figure: str = "skill") -> float:
        """A running figure of ``metric`` (NaN before enough predictions were scored)."""
        return self._number(f"recent/{figure}/{metric}")

    def last(self, metric: str, who: str = "skill") -> float:
        return self._number(f"last/{who}/{metric}")

    def count(self, key: str) -> int:
        value = self._number(key)
        return 0 if math.isnan(value) else int(value)

    @property
    def world_model(self) -> str:
        """Which world model made the newest scored prediction ('' before the first, or from a
        node that does not report it)."""
        value = self.status.values.get("last/world_model", "")
        return "" if value == "nan" else value

    @property
    def t_k(self) -> float:
        """Stamp of frame K of the newest scored prediction (NaN before the first)."""
        return self._number("last/t_K")

    @property
    def warns(self) -> bool:
        return self.status.level_name == "warn"


def find_self_evaluation(statuses: Mapping[str, StatusReading]) -> SelfEvaluationReading | None:
    """The self_evaluation status among ``read_diagnostics`` output (None when absent)."""
    for name, st in statuses.items():
        if C.split_status_name(name)[1] == C.DIAG_TASK_SELF_EVAL:
            return SelfEvaluationReading(st)
    return None

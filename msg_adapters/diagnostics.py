"""``diagnostic_msgs/DiagnosticArray`` builders and a reader for the contract's statuses.

One array per prediction, stamped ``t_K`` (the last observed frame), with

- ``dtwm/left_hand``, ``dtwm/right_hand`` (:func:`hand_status`): keys ``release_probability``
  (release within predicted frames 1-16), ``release_probability_chunk2`` (frames 17-32),
  ``in_contact`` (``true``/``false``), ``force``, ``force_trend``, ``contact_area``; level OK,
  WARN when the hand's data is missing or stale (the ``problems`` given, joined into the
  message). ``hardware_id`` is the glove's frame id.
- ``dtwm/predictor`` (:func:`predictor_status`): keys ``latency_ms``, ``windows_dropped``,
  ``model``, ``device``; level ERROR when ``errors`` are given (e.g. the model failed), WARN when
  only ``warnings`` are (inputs missing or malformed), else OK.

Values are strings, as DiagnosticStatus requires: floats with 6 significant digits (``nan``
when unknown), booleans ``true``/``false``, integers in decimal. Key names live in
``dtwm_data.keys`` (``DIAG_*``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Sequence

from dtwm_data import keys

from .types import LEVELS, MessageError, MessageTypes, level_value, make_header

_LEVEL_NAMES = {v: k for k, v in LEVELS.items()}


def format_value(value: Any) -> str:
    """A diagnostic value as its string form (see the module docstring)."""
    if value is None:
        return "nan"
    if isinstance(value, str):
        return value
    if isinstance(value, bool) or type(value).__name__ == "bool_":
        return "true" if bool(value) else "false"
    if isinstance(value, int) or (hasattr(value, "dtype") and value.dtype.kind in "iu"):
        return str(int(value))
    return f"{float(value):.6g}"


def _status(types: MessageTypes, name: str, level: str, message: str, hardware_id: str,
            values: Mapping[str, Any]):
    pairs = [types.KeyValue(key=str(k), value=format_value(v)) for k, v in values.items()]
    return types.DiagnosticStatus(level=types.level(level), name=name, message=message,
                                  hardware_id=hardware_id, values=pairs)


def hand_status(hand: str, *, types: MessageTypes, release_probability: float | None,
                release_probability_chunk2: float | None, in_contact: bool | None,
                force: float | None, force_trend: float | None, contact_area: float | None,
                problems: Sequence[str] = (), extra: Mapping[str, Any] | None = None):
    """The ``dtwm/<hand>_hand`` status. ``problems``: descriptions of missing or stale data
    (any -> WARN, joined into the message); ``extra``: further key/values appended after the
    contract's keys. None values are written as ``nan``."""
    if hand not in keys.HANDS:
        raise ValueError(f"hand must be one of {keys.HANDS}, got {hand!r}")
    for name, p in (("release_probability", release_probability),
                    ("release_probability_chunk2", release_probability_chunk2)):
        if p is not None and math.isfinite(p) and not 0.0 <= p <= 1.0:
            raise ValueError(f"{hand} {name} must be in [0, 1], got {p}")
    values = {
        keys.DIAG_KEY_RELEASE: release_probability,
        keys.DIAG_KEY_RELEASE_CHUNK2: release_probability_chunk2,
        keys.DIAG_KEY_IN_CONTACT: "nan" if in_contact is None else bool(in_contact),
        keys.DIAG_KEY_FORCE: force,
        keys.DIAG_KEY_FORCE_TREND: force_trend,
        keys.DIAG_KEY_CONTACT_AREA: contact_area,
        **(extra or {}),
    }
    problems = [p for p in problems if p]
    return _status(types, keys.DIAG_HAND[hand], "warn" if problems else "ok",
                   "; ".join(problems) if problems else "ok", keys.PRESSURE_FRAME_ID[hand], values)


def predictor_status(*, types: MessageTypes, latency_ms: float | None, windows_dropped: int,
                     model: str, device: str, errors: Sequence[str] = (),
                     warnings: Sequence[str] = (), extra: Mapping[str, Any] | None = None):
    """The ``dtwm/predictor`` status: ERROR with the ``errors`` as message when any, else WARN
    with the ``warnings``, else OK."""
    errors = [e for e in errors if e]
    warnings = [w for w in warnings if w]
    level = "error" if errors else "warn" if warnings else "ok"
    message = "; ".join(errors + warnings) if level != "ok" else "ok"
    values = {
        keys.DIAG_KEY_LATENCY: latency_ms,
        keys.DIAG_KEY_WINDOWS_DROPPED: int(windows_dropped),
        keys.DIAG_KEY_MODEL: str(model),
        keys.DIAG_KEY_DEVICE: str(device),
        **(extra or {}),
    }
    return _status(types, keys.DIAG_PREDICTOR, level, message, "dtwm", values)


def diagnostic_array(statuses: Iterable[Any], *, types: MessageTypes, stamp: Any):
    """A DiagnosticArray of ``statuses`` stamped ``stamp`` (t_K: float seconds or Time-like)."""
    return types.DiagnosticArray(header=make_header(stamp, "", types), status=list(statuses))


# ------------------------------------------------------------------------------ reading
@dataclass(frozen=True)
class StatusReading:
    """One DiagnosticStatus, decoded."""

    name: str
    level: int
    """0 OK, 1 WARN, 2 ERROR, 3 STALE."""
    message: str
    hardware_id: str
    values: dict[str, str] = field(default_factory=dict)

    @property
    def level_name(self) -> str:
        return _LEVEL_NAMES.get(self.level, str(self.level))

    def number(self, key: str) -> float:
        """``values[key]`` as a float (MessageError naming the key if absent or not a number)."""
        try:
            return float(self.values[key])
        except KeyError:
            raise MessageError(f"DiagnosticStatus[{self.name}].values", f"no key {key!r}") from None
        except ValueError:
            raise MessageError(f"DiagnosticStatus[{self.name}].values[{key}]",
                               f"not a number: {self.values[key]!r}") from None

    def flag(self, key: str) -> bool | None:
        """``values[key]`` 'true'/'false' -> bool; 'nan' (unknown) -> None."""
        text = self.values.get(key)
        if text not in ("true", "false", "nan"):
            raise MessageError(f"DiagnosticStatus[{self.name}].values[{key}]",
                               f"expected 'true' or 'false', got {text!r}")
        return None if text == "nan" else text == "true"


def read_diagnostics(msg: Any) -> dict[str, StatusReading]:
    """A DiagnosticArray (either backend) -> ``{status name: StatusReading}``."""
    out = {}
    for st in msg.status:
        out[str(st.name)] = StatusReading(
            name=str(st.name),
            level=level_value(st.level),
            message=str(st.message),
            hardware_id=str(st.hardware_id),
            values={str(kv.key): str(kv.value) for kv in st.values},
        )
    return out

"""``diagnostic_msgs/DiagnosticArray`` builders and a reader for the contract's statuses.

Revision 2 of the contract (docs/ros-interfaces.md): status names are ``<node fqn>: <task>``
(:func:`dtwm_msg_adapters.contract.status_name`), with

- ``... : left hand``, ``... : right hand`` (:func:`hand_status`): keys ``release_probability``
  (release within predicted frames 1-16), ``release_probability_chunk2`` (frames 17-32),
  ``in_contact`` (``true``/``false``), ``force``, ``force_trend``, ``contact_area``, read from
  one :class:`~dtwm_msg_adapters.contact.HandContact`; level OK, WARN when the hand's data is
  missing, stale or implausible (the ``problems`` given, joined into the message). An unknown
  release probability is written ``-1`` (``prediction.RELEASE_UNKNOWN``, as on the planner
  message), never ``nan``, so no reader parses a NaN out of it. The slip warning's keys
  (``slip_p_0.5s``, ``slip_p_1.0s``, ``release_p_0.5s``, ``release_p_1.0s``,
  ``time_to_event_s``, ``contract.DIAG_WARNING_KEYS``) follow, -1 when unknown.
  ``hardware_id`` is the glove's frame id.
- ``... : predictor`` (:func:`predictor_status`): keys ``latency_ms``, ``windows_dropped``,
  ``model``, ``device``, ``state``; level ERROR when ``errors`` are given (e.g. the model
  failed), WARN when only ``warnings`` are (inputs missing or malformed), else OK.

Values are strings, as DiagnosticStatus requires: floats with 6 significant digits (``nan``
when unknown), booleans ``true``/``false``, integers in decimal. Key names live in
``dtwm_msg_adapters.contract`` (``DIAG_*``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Sequence

from . import contract as C
from .contact import WARNING_FIELDS, HandContact
from .prediction import RELEASE_UNKNOWN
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


def _known(probability: float) -> float:
    return RELEASE_UNKNOWN if math.isnan(probability) else probability


def hand_status(node_fqn: str, contact: HandContact, *, types: MessageTypes,
                problems: Sequence[str] = (), extra: Mapping[str, Any] | None = None):
    """The ``<node_fqn>: <hand> hand`` status of one contact record. ``problems``: descriptions
    of missing, stale or implausible data (any -> WARN, joined into the message); ``extra``:
    further key/values appended after the contract's keys. Unknown values are ``nan``."""
    values = {
        C.DIAG_KEY_RELEASE: _known(contact.release_probability),
        C.DIAG_KEY_RELEASE_CHUNK2: _known(contact.release_probability_chunk2),
        C.DIAG_KEY_IN_CONTACT: "nan" if contact.in_contact is None else contact.in_contact,
        C.DIAG_KEY_FORCE: contact.force,
        C.DIAG_KEY_FORCE_TREND: contact.force_trend,
        C.DIAG_KEY_CONTACT_AREA: contact.contact_area,
        **{key: _known(getattr(contact, name))  # the slip warning, -1 unknown
           for key, name in zip(C.DIAG_WARNING_KEYS, WARNING_FIELDS)},
        **(extra or {}),
    }
    problems = [p for p in problems if p]
    return _status(types, C.status_name(node_fqn, C.DIAG_TASK_HAND[contact.hand]),
                   "warn" if problems else "ok", "; ".join(problems) if problems else "ok",
                   C.hand_hardware_id(contact.hand), values)


def predictor_status(node_fqn: str, *, types: MessageTypes, state: str, latency_ms: float | None,
                     windows_dropped: int, model: str, device: str, errors: Sequence[str] = (),
                     warnings: Sequence[str] = (), extra: Mapping[str, Any] | None = None):
    """The ``<node_fqn>: predictor`` status: ERROR with the ``errors`` as message when any, else
    WARN with the ``warnings``, else OK with the state as message."""
    if state not in C.STATES:
        raise ValueError(f"state must be one of {C.STATES}, got {state!r}")
    errors = [e for e in errors if e]
    warnings = [w for w in warnings if w]
    level = "error" if errors else "warn" if warnings else "ok"
    message = "; ".join(errors + warnings) if level != "ok" else state
    values = {
        C.DIAG_KEY_LATENCY: latency_ms,
        C.DIAG_KEY_WINDOWS_DROPPED: int(windows_dropped),
        C.DIAG_KEY_MODEL: str(model),
        C.DIAG_KEY_DEVICE: str(device),
        C.DIAG_KEY_STATE: state,
        **(extra or {}),
    }
    return _status(types, C.status_name(node_fqn, C.DIAG_TASK_PREDICTOR), level, message,
                   C.PREDICTOR_HARDWARE_ID, values)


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


def by_task(statuses: Mapping[str, StatusReading], node_fqn: str | None = None
            ) -> dict[str, StatusReading]:
    """``{task: StatusReading}`` of one node's statuses (``node_fqn`` None: the only node in
    ``statuses``; ValueError naming them when there are several)."""
    nodes = {C.split_status_name(name)[0] for name in statuses}
    if node_fqn is None:
        if len(nodes) > 1:
            raise ValueError(f"statuses of several nodes {sorted(nodes)}: name one")
        node_fqn = next(iter(nodes), "")
    return {C.split_status_name(name)[1]: st for name, st in statuses.items()
            if C.split_status_name(name)[0] == node_fqn}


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

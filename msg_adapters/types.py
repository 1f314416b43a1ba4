"""Message classes of the two backends, stamps, and the adapters' error type.

The adapters read messages by duck typing (any object with the message's fields) and build them
through a :class:`MessageTypes` namespace, so the same function serves

- **rclpy** (``ros_types()``): the generated Python classes of the ROS 2 Jazzy wheels
  (``sensor_msgs.msg.Image`` ...). Importing them does not start rclpy. Their ``uint8[]`` /
  ``float64[]`` fields are ``array.array`` objects ('B' / 'd').
- **rosbags** (``rosbags_types(typestore)``): the dataclasses of a rosbags typestore (the bag code
  uses ``Stores.ROS2_JAZZY``). Their sequence fields of primitives are numpy arrays and every
  field is a required constructor argument.

Per-backend handling of primitive-array fields (``Image.data``, ``JointTrajectoryPoint.positions``)
is concentrated in :meth:`MessageTypes.make`:

- rclpy: the generated constructor wraps its ``data`` argument in ``array.array('B', value)``,
  which iterates a numpy array element by element (~0.1 s for one 640x480 rgb8 frame), and its
  setter copies the result once more (``bytes`` in: two copies, ~1.5 ms). ``make`` constructs the
  message without the array and appends the bytes to the empty ``array.array`` with
  ``frombytes`` (a single memcpy; the whole Image build takes ~0.06 ms, see
  ``benchmarks/adapters.py``). This also holds with ``ROS_PYTHON_CHECK_FIELDS=1``, where the
  setter would otherwise check every byte's type and range in Python.
- rosbags: the array is passed as a numpy array of the field's dtype (a view when the input is
  already contiguous and of that dtype: no copy at all).

Reading the same fields: ``np.frombuffer`` on an ``array.array``, ``bytes`` or numpy array is
zero-copy; anything else (a list) goes through ``np.asarray``.

Stamps: ``builtin_interfaces/Time`` is (sec int32, nanosec uint32, nanosec < 1e9). Integer
nanoseconds (:func:`stamp_to_ns` / :func:`ns_to_stamp`) are exact; a nanosec of 1e9 or more is
refused (``stamp_to_ns`` raises, ``stamp_to_sec`` gives NaN), never read as extra seconds.
Float seconds (:func:`stamp_to_sec` / :func:`sec_to_stamp`) round to the nearest nanosecond;
for epoch-scale times a float64 has a resolution of ~0.24 us, and float -> stamp -> float
returns the same float (the nanosecond rounding error is far below half an ulp).
"""

from __future__ import annotations

import array
import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Mapping

import numpy as np

from dtwm_data.errors import SubjectError

NS_PER_S = 1_000_000_000

# ROS message names used by the adapters, (attribute on MessageTypes, package, message).
_MESSAGES = (
    ("Time", "builtin_interfaces", "Time"),
    ("Duration", "builtin_interfaces", "Duration"),
    ("Header", "std_msgs", "Header"),
    ("String", "std_msgs", "String"),
    ("Image", "sensor_msgs", "Image"),
    ("CompressedImage", "sensor_msgs", "CompressedImage"),
    ("CameraInfo", "sensor_msgs", "CameraInfo"),
    ("RegionOfInterest", "sensor_msgs", "RegionOfInterest"),
    ("Point", "geometry_msgs", "Point"),
    ("Quaternion", "geometry_msgs", "Quaternion"),
    ("Pose", "geometry_msgs", "Pose"),
    ("PoseArray", "geometry_msgs", "PoseArray"),
    ("KeyValue", "diagnostic_msgs", "KeyValue"),
    ("DiagnosticStatus", "diagnostic_msgs", "DiagnosticStatus"),
    ("DiagnosticArray", "diagnostic_msgs", "DiagnosticArray"),
    ("JointTrajectory", "trajectory_msgs", "JointTrajectory"),
    ("JointTrajectoryPoint", "trajectory_msgs", "JointTrajectoryPoint"),
    ("ColorRGBA", "std_msgs", "ColorRGBA"),
    ("ImageMarker", "visualization_msgs", "ImageMarker"),
)

LEVELS = {"ok": 0, "warn": 1, "error": 2, "stale": 3}
"""diagnostic_msgs/DiagnosticStatus levels by name."""


class MessageError(SubjectError, ValueError):
    """A message that does not have the layout the contract fixes.

    ``str(err)`` is ``"<field>: <reason>"`` (e.g. ``"Image.data: length 100 != height*step =
    1228800"``); the adapters do not know the topic, so the node's input callbacks
    (``dtwm_ros.wiring``) prefix it, and a log line says which topic and which field are wrong.
    """

    def __init__(self, field: str, reason: str):
        self.field = field
        super().__init__(field, reason)


@dataclass(frozen=True)
class MessageTypes:
    """The message classes of one backend; builders construct messages only through these."""

    backend: str
    """``"rclpy"`` or ``"rosbags"``."""
    Time: type
    Duration: type
    Header: type
    String: type
    Image: type
    CompressedImage: type
    CameraInfo: type
    RegionOfInterest: type
    Point: type
    Quaternion: type
    Pose: type
    PoseArray: type
    KeyValue: type
    DiagnosticStatus: type
    DiagnosticArray: type
    JointTrajectory: type
    JointTrajectoryPoint: type
    ColorRGBA: type
    ImageMarker: type

    def __post_init__(self):
        if self.backend not in ("rclpy", "rosbags"):
            raise ValueError(f"backend must be 'rclpy' or 'rosbags', got {self.backend!r}")

    def make(self, cls: type, arrays: Mapping[str, np.ndarray] | None = None, **fields: Any):
        """``cls(**fields)`` with primitive-array fields set without a per-element copy.

        ``arrays`` maps a field name to a numpy array already in the field's dtype (uint8 for
        ``uint8[]``, float64 for ``float64[]``); it is flattened in C order.
        """
        arrays = arrays or {}
        if self.backend == "rosbags":
            flat = {k: np.ascontiguousarray(v).reshape(-1) for k, v in arrays.items()}
            return cls(**fields, **flat)
        msg = cls(**fields)
        for name, value in arrays.items():
            seq = getattr(msg, name)  # a fresh, empty array.array of the field's typecode
            value = np.ascontiguousarray(value, dtype=np.dtype(seq.typecode)).reshape(-1)
            seq.frombytes(memoryview(value).cast("B"))
        return msg

    def level(self, name: str):
        """DiagnosticStatus level ``name`` ('ok', 'warn', 'error', 'stale') as this backend's
        field value: ``bytes`` of length 1 for rclpy (the IDL type ``byte``), ``int`` for
        rosbags."""
        value = LEVELS[name]
        return bytes([value]) if self.backend == "rclpy" else value


@lru_cache(maxsize=1)
def ros_types() -> MessageTypes:
    """The rclpy (generated Python) message classes. Does not initialise rclpy."""
    import importlib

    classes = {}
    for attr, pkg, name in _MESSAGES:
        classes[attr] = getattr(importlib.import_module(f"{pkg}.msg"), name)
    return MessageTypes(backend="rclpy", **classes)


def rosbags_types(typestore: Any = None) -> MessageTypes:
    """The message classes of a rosbags ``typestore`` (default: ``Stores.ROS2_JAZZY``)."""
    if typestore is None:
        typestore = jazzy_typestore()
    classes = {attr: typestore.types[f"{pkg}/msg/{name}"] for attr, pkg, name in _MESSAGES}
    return MessageTypes(backend="rosbags", **classes)


@lru_cache(maxsize=1)
def jazzy_typestore():
    """The rosbags typestore of ROS 2 Jazzy's message definitions, built once (it is
    immutable); the one the adapters, the bag writer and the bag reader share."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


# ------------------------------------------------------------------------------ reading
def as_uint8(data: Any) -> np.ndarray:
    """A ``uint8[]`` field (array.array, bytes, memoryview, numpy, list) -> 1-D uint8 array,
    zero-copy whenever the object exposes a buffer."""
    if isinstance(data, np.ndarray):
        flat = data.reshape(-1)
        if flat.dtype == np.uint8:
            return flat
        return flat.view(np.uint8) if flat.dtype.itemsize == 1 else flat.astype(np.uint8)
    try:
        return np.frombuffer(data, dtype=np.uint8)
    except TypeError:
        return np.asarray(data, dtype=np.uint8).reshape(-1)


def as_float64(data: Any) -> np.ndarray:
    """A ``float64[]`` field -> 1-D float64 array (zero-copy for array.array('d') / numpy)."""
    if isinstance(data, np.ndarray):
        return data.astype(np.float64, copy=False).reshape(-1)
    if isinstance(data, array.array) and data.typecode == "d":
        return np.frombuffer(data, dtype=np.float64)
    return np.asarray(data, dtype=np.float64).reshape(-1)


def level_value(level: Any) -> int:
    """A DiagnosticStatus ``level`` of either backend (bytes or int) -> int."""
    if isinstance(level, (bytes, bytearray)):
        if len(level) != 1:
            raise MessageError("DiagnosticStatus.level", f"expected one byte, got {level!r}")
        return level[0]
    return int(level)


# ------------------------------------------------------------------------------- stamps
def stamp_error(stamp: Any) -> str | None:
    """Why ``stamp`` (Time or Header) is not a valid ``builtin_interfaces/Time``, or None.

    ``nanosec`` must be in [0, 1e9): a larger value is not "extra seconds" but a publisher bug
    (REP 103 / builtin_interfaces define the field as the fraction of a second)."""
    stamp = getattr(stamp, "stamp", stamp)
    nanosec = int(stamp.nanosec)
    if not 0 <= nanosec < NS_PER_S:
        return f"nanosec {nanosec} outside [0, {NS_PER_S})"
    return None


def stamp_to_ns(stamp: Any) -> int:
    """``builtin_interfaces/Time`` (or a Header, via its ``stamp``) -> integer nanoseconds.

    Raises:
        MessageError: ``nanosec`` outside [0, 1e9) (field ``Time.nanosec``).
    """
    stamp = getattr(stamp, "stamp", stamp)
    why = stamp_error(stamp)
    if why:
        raise MessageError("Time.nanosec", why)
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def stamp_to_sec(stamp: Any) -> float:
    """``builtin_interfaces/Time`` (or a Header) -> float seconds (nearest float64).

    An invalid stamp (:func:`stamp_error`) gives NaN, never a wrong time: the callers hand the
    value to ``dtwm_data.window.StreamWindow``, which drops and counts a non-finite stamp as
    ``<stream>/invalid_stamp``, so no decode site can forget the check."""
    stamp = getattr(stamp, "stamp", stamp)
    if stamp_error(stamp):
        return math.nan
    return int(stamp.sec) + int(stamp.nanosec) / NS_PER_S


def sec_to_ns(seconds: float) -> int:
    """Float seconds -> integer nanoseconds, rounded to the nearest nanosecond.

    ``seconds - floor(seconds)`` is exact in float64, so the only rounding is the final one.
    """
    seconds = float(seconds)
    if not math.isfinite(seconds):
        raise ValueError(f"stamp must be finite, got {seconds}")
    whole = math.floor(seconds)
    return whole * NS_PER_S + round((seconds - whole) * NS_PER_S)


def ns_to_stamp(ns: int, types: MessageTypes):
    """Integer nanoseconds -> ``builtin_interfaces/Time`` (nanosec always in [0, 1e9))."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    if not -(2**31) <= sec < 2**31:
        raise ValueError(f"stamp {ns} ns does not fit builtin_interfaces/Time (int32 seconds)")
    return types.Time(sec=sec, nanosec=nanosec)


def sec_to_stamp(seconds: float, types: MessageTypes):
    """Float seconds -> ``builtin_interfaces/Time``, rounded to the nearest nanosecond."""
    return ns_to_stamp(sec_to_ns(seconds), types)


def ns_to_duration(ns: int, types: MessageTypes):
    """Integer nanoseconds -> ``builtin_interfaces/Duration``."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    return types.Duration(sec=sec, nanosec=nanosec)


def to_stamp(stamp: Any, types: MessageTypes):
    """A stamp given as float seconds or an existing Time-like object -> this backend's Time.

    Integers are seconds too (use :func:`ns_to_stamp` for nanoseconds)."""
    if hasattr(stamp, "sec") and hasattr(stamp, "nanosec"):
        return types.Time(sec=int(stamp.sec), nanosec=int(stamp.nanosec))
    return sec_to_stamp(stamp, types)


def make_header(stamp: Any, frame_id: str, types: MessageTypes):
    """``std_msgs/Header`` from a stamp (float seconds or Time-like) and a frame id."""
    return types.Header(stamp=to_stamp(stamp, types), frame_id=str(frame_id))

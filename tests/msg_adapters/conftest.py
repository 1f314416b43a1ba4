"""Fixtures for the adapter tests: both message backends, and a trip over the wire.

``wire(msg)`` serialises a message built with one backend and deserialises it with both
(rclpy's C typesupport and rosbags' CDR codec), so every round trip also proves the message is
well-formed CDR that the other side reads identically.
"""

from __future__ import annotations

import pytest

from dtwm_msg_adapters.types import ros_types, rosbags_types


@pytest.fixture(params=["rclpy", "rosbags"])
def types(request):
    return ros_types() if request.param == "rclpy" else rosbags_types()


def _typename(msg) -> str:
    name = getattr(msg, "__msgtype__", None)
    if name:
        return name
    return f"{type(msg).__module__.split('.')[0]}/msg/{type(msg).__name__}"


def _rclpy_class(typename: str):
    import importlib

    pkg, _, name = typename.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


@pytest.fixture
def wire():
    from rclpy.serialization import deserialize_message, serialize_message

    from dtwm_msg_adapters.types import jazzy_typestore

    store = jazzy_typestore()

    def trip(msg) -> list:
        """[msg decoded by rclpy, msg decoded by rosbags]."""
        typename = _typename(msg)
        if hasattr(msg, "__msgtype__"):
            raw = bytes(store.serialize_cdr(msg, typename))
        else:
            raw = serialize_message(msg)
        return [deserialize_message(raw, _rclpy_class(typename)), _rosbags_decode(raw, typename)]

    def _rosbags_decode(raw: bytes, typename: str):
        # rclpy.serialization.serialize_message (Jazzy, Fast-CDR) sizes its buffer with 4 spare
        # bytes per empty float64[] (JointTrajectoryPoint.velocities, ...), which rosbags' strict
        # deserialize_cdr refuses as a size mismatch. Decode with the same generated function and
        # require only that the decoded part ends inside the buffer.
        assert raw[:2] == b"\x00\x01", "little-endian CDR expected"
        msgdef = store.get_msgdef(typename)
        message, pos = msgdef.deserialize_cdr_le(raw[4:], 0, msgdef.cls, store)
        assert pos + 4 <= len(raw)
        return message

    return trip

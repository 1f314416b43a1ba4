"""The Foxglove bridge: conversions (no server) and a real bridge process served over loopback,
read with a WebSocket client speaking the Foxglove protocol (``foxglove.sdk.v1`` subprotocol:
serverInfo, advertise, subscribe, binary message data). Skipped only when the optional
foxglove-sdk is absent (requirements-foxglove.txt; requirements-dev.txt installs it)."""

from __future__ import annotations

import json
import struct
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from ports import free_port

pytest.importorskip("rclpy")
pytest.importorskip("foxglove")

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "reliability"))
from harness import Injector, NodeProcess, wait_for  # noqa: E402

from dtwm_msg_adapters import contract as C  # noqa: E402

OP_MESSAGE_DATA = 0x01  # foxglove websocket protocol: server -> client binary opcode


def test_conversions_of_images_markers_and_diagnostics():
    from dtwm_msg_adapters.diagnostics import diagnostic_array
    from dtwm_msg_adapters.image import rgb_to_compressed, rgb_to_image
    from dtwm_msg_adapters.overlay import hand_markers
    from dtwm_msg_adapters.types import ros_types
    from dtwm_ros import foxglove_bridge as FB

    types = ros_types()
    rgb = np.zeros((48, 64, 3), np.uint8)
    # the SDK's messages are opaque (encode() only): their repr shows the fields
    raw = repr(FB.raw_image(rgb_to_image(rgb, types=types, stamp=12.5, frame_id="cam")))
    for field in ('width=64', 'height=48', 'encoding="rgb8"', 'frame_id="cam"', 'step=192',
                  'Timestamp { sec: 12, nsec: 500000000 }'):
        assert field in raw, (field, raw[:200])
    jpg = repr(FB.compressed_image(rgb_to_compressed(rgb, "jpeg", types=types, stamp=1.0)))
    assert 'format="jpeg"' in jpg
    markers = hand_markers(types=types, stamp=3.0, frame_id="cam", hw=(48, 64),
                           centroids=np.array([[0.5, 0.25], [0.5, 0.75]]),
                           visible=np.array([True, True]), in_contact=[True, False],
                           lifetime_ns=10**8, trails=np.full((4, 2, 2), 0.5),
                           trails_visible=np.ones((4, 2), bool))
    ann = repr(FB.annotations(markers))
    circles = sum(int(m.type) == FB.CIRCLE for m in markers)
    strips = sum(int(m.type) == FB.LINE_STRIP for m in markers)
    assert circles == 2 and strips >= 1
    assert ann.count("CircleAnnotation {") == circles
    assert ann.count("PointsAnnotation {") == strips
    assert "Point2 { x: 16.0, y: 24.0 }" in ann  # the left hand at (0.5, 0.25) of 48x64
    diag = FB.diagnostics_json(diagnostic_array([], types=types, stamp=2.0))
    assert json.loads(json.dumps(diag)) == {"stamp_ns": 2_000_000_000, "status": {}}


def _message_data(ws, timeout: float):
    """The next binary message-data frame: (subscription id, log time ns, payload)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            frame = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
        except TimeoutError:
            break
        if isinstance(frame, bytes) and frame[0] == OP_MESSAGE_DATA:
            sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
            return sub_id, log_time, frame[13:]
    return None


def test_bridge_serves_the_channels_over_loopback():
    websockets = pytest.importorskip("websockets.sync.client")
    from dtwm_msg_adapters.diagnostics import diagnostic_array
    from dtwm_msg_adapters.image import rgb_to_image

    port = free_port()
    bridge = NodeProcess("dtwm_ros.foxglove_bridge", "-r", "__ns:=/fox", "-p", f"port:={port}")
    inj = Injector()
    try:
        assert wait_for(lambda: bridge.saw("Foxglove WebSocket server on"), 60), bridge.output
        with websockets.connect(f"ws://127.0.0.1:{port}",
                                subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"],
                                open_timeout=10) as ws:
            assert ws.subprotocol in ("foxglove.sdk.v1", "foxglove.websocket.v1")
            ops: dict[str, dict] = {}
            channels: dict[str, dict] = {}
            deadline = time.monotonic() + 10
            while len(channels) < 6 and time.monotonic() < deadline:
                msg = json.loads(ws.recv(timeout=10))
                ops[msg["op"]] = msg
                if msg["op"] == "advertise":
                    channels.update({c["topic"]: c for c in msg["channels"]})
            assert "serverInfo" in ops
            expected = {"/fox/camera/image_raw", "/fox/dtwm/predicted_frames",
                        "/fox/dtwm/predicted_frames/overlay", "/fox/dtwm/camera_overlay",
                        "/fox/dtwm/prediction", "/diagnostics"}
            assert expected <= set(channels), sorted(channels)
            assert channels["/fox/camera/image_raw"]["schemaName"] == "foxglove.RawImage"
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": 1, "channelId": channels["/diagnostics"]["id"]},
                {"id": 2, "channelId": channels["/fox/camera/image_raw"]["id"]}]}))
            got: dict[int, bytes] = {}
            deadline = time.monotonic() + 30
            rgb = np.full((48, 64, 3), 7, np.uint8)
            while len(got) < 2 and time.monotonic() < deadline:
                inj.publish("/fox/camera/image_raw", rgb_to_image(rgb, types=inj.types,
                                                                  stamp=5.0, frame_id="cam"))
                inj.publish(C.TOPIC_DIAGNOSTICS, diagnostic_array([], types=inj.types,
                                                                  stamp=5.0))
                item = _message_data(ws, 1.0)
                if item is not None:
                    got[item[0]] = item[2]
            assert set(got) == {1, 2}, bridge.output
            assert json.loads(got[1]) == {"stamp_ns": 5_000_000_000, "status": {}}
            assert len(got[2]) > 48 * 64 * 3  # a RawImage carrying the frame's bytes
        assert bridge.proc.poll() is None
    finally:
        inj.close()
        bridge.close()

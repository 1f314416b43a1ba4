"""ImageMarker overlays: one circle per visible hand (filled in contact), a predicted path."""

from __future__ import annotations

import numpy as np

from dtwm_msg_adapters.overlay import CIRCLE, LINE_STRIP, draw_markers, hand_markers
from dtwm_msg_adapters.types import stamp_to_ns


def _markers(types, **kw):
    args = dict(types=types, stamp=10.5, frame_id="chest_camera", hw=(100, 200),
                centroids=np.array([[0.5, 0.25], [0.2, 0.8]]), visible=np.array([True, True]),
                in_contact=[True, False], lifetime_ns=33_000_000)
    return hand_markers(**{**args, **kw})


def test_circles_at_the_centroids_in_pixels(types, wire):
    left, right = _markers(types)
    assert (left.type, right.type) == (CIRCLE, CIRCLE)
    assert (left.position.x, left.position.y) == (50.0, 50.0)  # x = 0.25 * 200, y = 0.5 * 100
    assert left.filled == 1 and right.filled == 0  # filled while in contact
    assert (left.outline_color.r, left.outline_color.g) == (1.0, 0.0)  # the left hand is red
    assert left.ns == "dtwm/left" and left.id != right.id
    for decoded in wire(left):
        assert stamp_to_ns(decoded.header.stamp) == 10_500_000_000
        assert decoded.lifetime.nanosec == 33_000_000


def test_invisible_hands_are_not_drawn_and_trails_are_line_strips(types):
    trails = np.stack([np.array([[0.1 * i, 0.1], [0.5, 0.5]]) for i in range(5)])
    vis = np.ones((5, 2), bool)
    vis[:, 1] = False
    out = _markers(types, visible=np.array([True, False]), trails=trails, trails_visible=vis)
    assert [m.type for m in out] == [CIRCLE, LINE_STRIP]
    assert len(out[1].points) == 5 and out[1].points[-1].y == 40.0


def test_draw_markers_paints_the_hand_colour(types):
    img = np.zeros((100, 200, 3), np.uint8)
    drawn = draw_markers(img, _markers(types))
    assert drawn[50, 50, 0] > 0 and drawn[50, 50, 1] == 0  # inside the filled red circle
    assert drawn[20, 160].sum() == 0  # the right hand's circle is an outline only
    assert img.sum() == 0  # the input is untouched

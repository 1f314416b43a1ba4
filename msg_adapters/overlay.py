"""``visualization_msgs/ImageMarker`` overlays of the predicted hand positions and contact state.

Foxglove's Image panel (and rqt_image_overlay) draw ImageMarkers over the image whose stamp they
carry. Per hand, in the hand's colour (``keys.HAND_COLORS``, the skeleton render's colours):

- a ``CIRCLE`` at the hand's centroid, filled (translucent) while the hand is in contact at
  ``t_K`` and an outline otherwise;
- on the camera overlay also a ``LINE_STRIP`` through the hand's predicted centroids, so the
  camera image shows where each hand is predicted to go.

Positions are pixels of the image the markers are drawn on (``hw``), from normalised (y, x)
centroids. Marker ids are stable per hand and kind (``ns`` ``dtwm/<hand>``), and ``lifetime``
makes a viewer drop them when the next set is due. :func:`draw_markers` renders received
markers onto an image (the README's picture is drawn this way from the node's messages).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from dtwm_data import keys

from .types import MessageTypes, make_header, ns_to_duration

CIRCLE, LINE_STRIP = 0, 1  # visualization_msgs/ImageMarker type constants
ADD = 0
FILL_ALPHA = 0.35
RADIUS_FRACTION = 0.05  # circle radius as a share of the image's shorter side


def _color(types: MessageTypes, rgb: Sequence[int], alpha: float = 1.0):
    r, g, b = (c / 255.0 for c in rgb)
    return types.ColorRGBA(r=r, g=g, b=b, a=float(alpha))


def _point(types: MessageTypes, yx: np.ndarray, hw: tuple[int, int]):
    return types.Point(x=float(yx[1] * hw[1]), y=float(yx[0] * hw[0]), z=0.0)


def _marker(types: MessageTypes, header, hand: str, kind: int, lifetime_ns: int, **fields: Any):
    h = keys.HANDS.index(hand)
    defaults = dict(position=types.Point(x=0.0, y=0.0, z=0.0), scale=1.0, filled=0,
                    fill_color=_color(types, (0, 0, 0), 0.0), points=[], outline_colors=[])
    return types.ImageMarker(header=header, ns=f"dtwm/{hand}", id=2 * h + kind, type=kind,
                             action=ADD, lifetime=ns_to_duration(lifetime_ns, types),
                             outline_color=_color(types, keys.HAND_COLORS[hand]),
                             **{**defaults, **fields})


def hand_markers(*, types: MessageTypes, stamp: Any, frame_id: str, hw: tuple[int, int],
                 centroids: np.ndarray, visible: np.ndarray, in_contact: Sequence[bool | None],
                 lifetime_ns: int, trails: np.ndarray | None = None,
                 trails_visible: np.ndarray | None = None) -> list:
    """The markers of one image: ``centroids`` (2, 2) normalised (y, x) per hand, ``visible``
    (2,), ``in_contact`` per hand; ``trails`` (N, 2, 2) with ``trails_visible`` (N, 2): the
    predicted path drawn as a line strip. Nothing is drawn for a hand that is not visible."""
    header = make_header(stamp, frame_id, types)
    radius = RADIUS_FRACTION * min(hw)
    out = []
    for h, hand in enumerate(keys.HANDS):
        if visible[h] and np.isfinite(centroids[h]).all():
            filled = bool(in_contact[h])
            out.append(_marker(types, header, hand, CIRCLE, lifetime_ns,
                               position=_point(types, centroids[h], hw), scale=float(radius),
                               filled=int(filled),
                               fill_color=_color(types, keys.HAND_COLORS[hand],
                                                 FILL_ALPHA if filled else 0.0)))
        if trails is not None:
            path = trails[:, h][trails_visible[:, h] & np.isfinite(trails[:, h]).all(axis=1)]
            if len(path) >= 2:
                out.append(_marker(types, header, hand, LINE_STRIP, lifetime_ns, scale=2.0,
                                   points=[_point(types, p, hw) for p in path]))
    return out


def draw_markers(rgb: np.ndarray, markers: Sequence[Any]) -> np.ndarray:
    """A copy of ``rgb`` (H, W, 3) uint8 with ImageMarker ``CIRCLE`` / ``LINE_STRIP`` markers
    drawn (either message backend), as an image viewer would show them."""
    import cv2

    out = np.ascontiguousarray(rgb).copy()
    for m in markers:
        c = m.outline_color
        color = tuple(int(round(255 * v)) for v in (c.r, c.g, c.b))
        if int(m.type) == CIRCLE:
            centre = (int(round(m.position.x)), int(round(m.position.y)))
            radius = max(1, int(round(m.scale)))
            if int(m.filled):
                layer = out.copy()
                cv2.circle(layer, centre, radius, color, -1, cv2.LINE_AA)
                a = float(m.fill_color.a)
                out = cv2.addWeighted(layer, a, out, 1.0 - a, 0.0)
            cv2.circle(out, centre, radius, color, 2, cv2.LINE_AA)
        elif int(m.type) == LINE_STRIP and len(m.points) >= 2:
            pts = np.array([[p.x, p.y] for p in m.points], np.float64).round().astype(np.int32)
            cv2.polylines(out, [pts], False, color, max(1, int(round(m.scale))), cv2.LINE_AA)
    return out

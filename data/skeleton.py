"""Hand skeletons: pinhole projection of WiLoR joints, the two-colour skeleton render, hand
centroids recovered from it, their reduction to latent frames, and region positions.

The render is the hand-conditioning stream the model receives; the tactile pathway places each
hand's reading at the centroid of that hand's colour in it (paper, sections "Tactile
conditioning at the hands" and appendix "Tactile sensor layout").
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from . import keys


@dataclass(frozen=True)
class Pinhole:
    """A fixed pinhole camera for projecting camera-frame joints (metres) to pixels."""

    fx: float
    """Focal length along x, pixels."""
    fy: float
    """Focal length along y, pixels."""
    cx: float
    """Principal point x, pixels."""
    cy: float
    """Principal point y, pixels."""
    width: int = keys.CAMERA_W
    """Image width the intrinsics refer to."""
    height: int = keys.CAMERA_H
    """Image height the intrinsics refer to."""

    def __post_init__(self):
        if not (self.fx > 0 and self.fy > 0 and self.width > 0 and self.height > 0):
            raise ValueError(f"invalid pinhole {self}")

    @classmethod
    def wilor_default(cls, width: int = keys.CAMERA_W, height: int = keys.CAMERA_H) -> "Pinhole":
        """WiLoR's full-image convention: f = 5000/256 * max(W, H), principal point at the centre."""
        f = keys.WILOR_FOCAL_SCALE * max(width, height)
        return cls(fx=f, fy=f, cx=width / 2.0, cy=height / 2.0, width=width, height=height)

    def project(self, points: np.ndarray, out_hw: tuple[int, int] | None = None) -> np.ndarray:
        """(..., 3) camera-frame points -> (..., 2) pixel (x, y) in an image of ``out_hw``.

        ``out_hw`` rescales from the intrinsics' image size (as resizing the frame would);
        points at or behind the camera (z <= 0) give NaN.
        """
        points = np.asarray(points, dtype=np.float64)
        z = points[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            x = self.fx * points[..., 0] / z + self.cx
            y = self.fy * points[..., 1] / z + self.cy
        bad = ~(z > 1e-6)
        x = np.where(bad, np.nan, x)
        y = np.where(bad, np.nan, y)
        if out_hw is not None:
            x = x * (out_hw[1] / self.width)
            y = y * (out_hw[0] / self.height)
        return np.stack([x, y], axis=-1)


# ------------------------------------------------------------------------------ rendering
# Pixel convention: pixel (i, j) covers [j, j+1) x [i, i+1) in the continuous coordinates that
# ``Pinhole.project`` returns (the principal point W/2 is the image centre). OpenCV draws a point
# at integer coordinate p on pixel p, so drawing happens at p - 0.5; centroids are reported as
# (mean pixel index + 0.5) / size and region positions in the projection's coordinates, so the
# three agree to sub-pixel accuracy.
_SHIFT = 4  # OpenCV fixed-point bits: sub-pixel endpoints
_SCALE = 1 << _SHIFT
_FAR = 8.0  # segments reaching farther than this many image sizes outside are not drawn


def line_style(out_hw: tuple[int, int]) -> tuple[int, int]:
    """(line thickness, joint radius) in pixels, scaled with the image: 3 and 4 at 480 rows."""
    s = min(out_hw) / float(keys.CAMERA_H)
    return max(1, int(round(3.0 * s))), max(1, int(round(4.0 * s)))


def _fixed_point(pts: np.ndarray, out_hw: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """(..., 2) pixel (x, y) -> OpenCV fixed-point int coordinates and a drawable flag."""
    h, w = out_hw
    lim = _FAR * max(h, w)
    ok = np.isfinite(pts).all(axis=-1) & (np.abs(pts) < lim).all(axis=-1)
    fixed = np.round((np.where(ok[..., None], pts, 0.0) - 0.5) * _SCALE).astype(np.int64)
    return fixed, ok


def _draw_hand(img: np.ndarray, fixed: np.ndarray, ok: np.ndarray, color: tuple[int, int, int],
               thickness: int, radius: int) -> None:
    """Bones, then joints, of one hand: fixed (21, 2) int, ok (21,) bool."""
    for a, b in keys.HAND_BONES:
        if ok[a] and ok[b]:
            cv2.line(img, tuple(fixed[a].tolist()), tuple(fixed[b].tolist()), color,
                     thickness, cv2.LINE_8, _SHIFT)
    for j in np.flatnonzero(ok):
        cv2.circle(img, tuple(fixed[j].tolist()), radius * _SCALE, color, -1, cv2.LINE_8, _SHIFT)


def _check_joints(joints: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    joints = np.asarray(joints, dtype=np.float64)
    valid = np.asarray(valid, dtype=bool)
    t = joints.shape[0] if joints.ndim else 0
    if joints.shape != (t, 2, keys.NUM_JOINTS, 3) or valid.shape != (t, 2):
        raise ValueError(
            f"joints must be (T, 2, 21, 3) and valid (T, 2), got {joints.shape}, {valid.shape}"
        )
    return joints, valid


def render_skeletons(joints: np.ndarray, valid: np.ndarray, cam: Pinhole,
                     out_hw: tuple[int, int] | None = None, *, thickness: int | None = None,
                     radius: int | None = None) -> np.ndarray:
    """Draw both hands' skeletons on black: (T, 2, 21, 3) joints -> (T, H, W, 3) uint8 RGB.

    Left is pure red and right pure green (``keys.HAND_COLORS``), OpenPose bones
    (``keys.HAND_BONES``) and filled joint discs, without antialiasing so every drawn pixel
    keeps its hand's exact colour. The left hand is drawn first: where the hands overlap, the
    right hand's pixels win. Hands with ``valid`` False, and joints that do not project
    (behind the camera, NaN), are not drawn. ``out_hw`` defaults to the camera's size.
    """
    joints, valid = _check_joints(joints, valid)
    out_hw = (cam.height, cam.width) if out_hw is None else (int(out_hw[0]), int(out_hw[1]))
    th, rad = line_style(out_hw)
    th = th if thickness is None else int(thickness)
    rad = rad if radius is None else int(radius)
    fixed, ok = _fixed_point(cam.project(joints, out_hw), out_hw)  # (T, 2, 21, 2), (T, 2, 21)
    out = np.zeros((joints.shape[0],) + out_hw + (3,), dtype=np.uint8)
    colors = [keys.HAND_COLORS[h] for h in keys.HANDS]
    for t in range(joints.shape[0]):
        for h in range(2):
            if valid[t, h]:
                _draw_hand(out[t], fixed[t, h], ok[t, h], colors[h], th, rad)
    return out


def _as_frames(render: np.ndarray) -> tuple[np.ndarray, tuple[int, ...]]:
    """(..., H, W, 3) render -> contiguous uint8 (N * H, W, 3) stack and the leading shape."""
    render = np.asarray(render)
    if render.ndim < 3 or render.shape[-1] != 3:
        raise ValueError(f"render must be (..., H, W, 3), got {render.shape}")
    if render.dtype != np.uint8:
        render = np.clip(np.round(render), 0, 255).astype(np.uint8)
    h, w = render.shape[-3:-1]
    return np.ascontiguousarray(render.reshape(-1, w, 3)), render.shape[:-3] + (h,)


def _dominance(stack: np.ndarray) -> list[np.ndarray]:
    """Per hand, (N * H, W) uint8: its colour channel minus the larger other one, saturated at 0.

    OpenCV's saturating uint8 arithmetic keeps this a few milliseconds for a 49-frame clip.
    """
    planes = cv2.split(stack)
    out = []
    for hand in keys.HANDS:
        c = int(np.argmax(keys.HAND_COLORS[hand]))
        a, b = (planes[k] for k in range(3) if k != c)
        out.append(cv2.subtract(planes[c], cv2.max(a, b)))
    return out


def hand_masks(render: np.ndarray, dominance: int = 128) -> np.ndarray:
    """(..., H, W, 3) RGB render -> (..., 2, H, W) bool pixels of each hand's colour.

    A pixel belongs to a hand when that hand's colour channel exceeds both other channels by at
    least ``dominance``: exact for the render, tolerant of mild compression, and never true for
    grey pixels (such as grayscale tactile panels drawn into the same stream).
    """
    stack, lead_h = _as_frames(render)
    masks = [d >= dominance for d in _dominance(stack)]  # 2 x (N * H, W)
    lead, h = lead_h[:-1], lead_h[-1]
    w = stack.shape[1]
    return np.stack([m.reshape(lead + (h, w)) for m in masks], axis=-3)


def skeleton_centroids(joints: np.ndarray, valid: np.ndarray, frame_hw: tuple[int, int],
                       out_hw: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Hand centroids of the rendered skeletons, the way the node places a hand at frame K.

    joints (T, 2, 21, 3) camera-frame, valid (T, 2); ``frame_hw`` the camera image the joints
    were estimated on, whose WiLoR full-image intrinsics (``Pinhole.wilor_default``) project
    them (the one intrinsics choice: a camera of another size gets its own focal length);
    ``out_hw`` the render size. Returns ((T, 2, 2) normalised (y, x), (T, 2) bool).
    """
    cam = Pinhole.wilor_default(width=int(frame_hw[1]), height=int(frame_hw[0]))
    return hand_centroids(render_skeletons(joints, valid, cam, out_hw))


def hand_centroids(render: np.ndarray, min_pixels: int = keys.MIN_HAND_PIXELS,
                   dominance: int = 128) -> tuple[np.ndarray, np.ndarray]:
    """Each hand's colour centroid in a (T, H, W, 3) render (see :func:`hand_masks`).

    Returns (centroids (T, 2, 2) float32 normalised (y, x) = (mean pixel index + 0.5) / size,
    in [0, 1]; valid (T, 2) bool, True with at least ``min_pixels`` pixels of the colour).
    Invalid centroids are 0.
    """
    render = np.asarray(render)
    if render.ndim != 4:
        raise ValueError(f"render must be (T, H, W, 3), got {render.shape}")
    stack, (t, h) = _as_frames(render)
    w = stack.shape[1]
    cen = np.zeros((t, 2, 2), dtype=np.float64)
    valid = np.zeros((t, 2), dtype=bool)
    for k, dom in enumerate(_dominance(stack)):
        binary = cv2.threshold(dom, dominance - 1, 1, cv2.THRESH_BINARY)[1]  # (T * H, W) 0/1
        for i in range(t):
            m = cv2.moments(binary[i * h:(i + 1) * h], binaryImage=True)
            if m["m00"] >= min_pixels:
                valid[i, k] = True
                cen[i, k] = ((m["m01"] / m["m00"] + 0.5) / h, (m["m10"] / m["m00"] + 0.5) / w)
    return cen.astype(np.float32), valid


def latent_groups(num_frames: int, group: int = keys.TEMPORAL_GROUP) -> np.ndarray:
    """(T,) latent index of each pixel frame: frame 0 -> 0, frames 4k-3..4k -> k.

    ``num_frames`` must be 1 + group * n (13 -> 4 latents, 49 -> 13).
    """
    if num_frames < 1 or (num_frames - 1) % group:
        raise ValueError(f"number of pixel frames must be 1 + {group}n, got {num_frames}")
    t = np.arange(num_frames)
    return (t + group - 1) // group


def latent_reduce(values: np.ndarray, weights: np.ndarray, group: int = keys.TEMPORAL_GROUP
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Validity-weighted mean of per-pixel-frame ``values`` over the autoencoder's groups.

    ``values`` (T, ...) and ``weights`` (T, ...) where weights' shape is a prefix of values'
    (e.g. centroids (T, 2, 2) with validity (T, 2)); T = 1 + group * n. Returns (reduced
    (L, ...) float, L = 1 + n; reduced validity (L, ...weights dims) bool = any weight > 0 in the
    group). Groups without weight reduce to 0; values where the weight is 0 are ignored even if
    NaN.
    """
    values = np.asarray(values)
    weights = np.asarray(weights)
    if values.shape[: weights.ndim] != weights.shape or weights.ndim < 1:
        raise ValueError(f"weights {weights.shape} must be a prefix of values {values.shape}")
    w = weights.astype(np.float64)
    if np.any(w < 0) or not np.all(np.isfinite(w)):
        raise ValueError("weights must be finite and non-negative")
    groups = latent_groups(values.shape[0], group)
    starts = np.flatnonzero(np.r_[True, groups[1:] != groups[:-1]])  # first frame of each group
    wv = np.broadcast_to(w.reshape(w.shape + (1,) * (values.ndim - w.ndim)), values.shape)
    num = np.add.reduceat(np.where(wv > 0, values * wv, 0.0), starts, axis=0)
    den = np.add.reduceat(wv, starts, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        reduced = np.where(den > 0, num / den, 0.0)
    out_dtype = values.dtype if np.issubdtype(values.dtype, np.floating) else np.float32
    valid = np.add.reduceat((w > 0).astype(np.int64), starts, axis=0) > 0
    return reduced.astype(out_dtype), valid


def region_points(joints: np.ndarray) -> np.ndarray:
    """(..., 21, 3) joints -> (..., 6, 3): fingertips 4, 8, 12, 16, 20, then the palm (mean of
    joints 0, 5, 9, 13, 17 in 3D)."""
    joints = np.asarray(joints, dtype=np.float64)
    tips = joints[..., list(keys.FINGERTIP_JOINTS), :]  # (..., 5, 3)
    palm = joints[..., list(keys.PALM_JOINTS), :].mean(axis=-2, keepdims=True)  # (..., 1, 3)
    return np.concatenate([tips, palm], axis=-2)


def region_positions(joints: np.ndarray, valid: np.ndarray, cam: Pinhole,
                     out_hw: tuple[int, int] | None = None) -> np.ndarray:
    """(T, 2, 21, 3) joints -> (T, 2, 6, 3) float32 (x_px, y_px, valid) of the six regions.

    Projected with the function that renders the skeleton, so regions and render align. A
    region is invalid when its hand is invalid or its point does not project inside the image
    (0 <= x < W, 0 <= y < H); invalid regions are (0, 0, 0).
    """
    joints, valid = _check_joints(joints, valid)
    out_hw = (cam.height, cam.width) if out_hw is None else (int(out_hw[0]), int(out_hw[1]))
    px = cam.project(region_points(joints), out_hw)  # (T, 2, 6, 2)
    x, y = px[..., 0], px[..., 1]
    with np.errstate(invalid="ignore"):
        inside = (x >= 0) & (x < out_hw[1]) & (y >= 0) & (y < out_hw[0])
    ok = valid[..., None] & inside  # (T, 2, 6)
    out = np.zeros(ok.shape + (3,), dtype=np.float32)
    out[..., 0] = np.where(ok, x, 0.0)
    out[..., 1] = np.where(ok, y, 0.0)
    out[..., 2] = ok
    return out

"""The visible world of the synthetic corpus: hand kinematics in the head-camera frame, the
scene (a textured background per scene, coloured objects), hand and object motion from the
event timeline (``synth_events``), and the chest-camera frames.

Hands are dark glove shapes drawn from the same 3D joints that are written to
``wilor_hands.json`` and projected with the pinhole the reader uses (WiLoR's full-image
convention by default, focal 12,500 px at 640x480). With real hand sizes that focal puts a hand
about 17 m from the camera for it to span ~130 px; the depth is only a scale, and everything is
consistent with the projection, which is what the reader and the renderer rely on.

Colours are given RGB; frames are drawn BGR (OpenCV order, what cv2.VideoWriter takes).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from . import keys
from .skeleton import Pinhole
from .synth_events import SLIP, HandEvents, min_jerk

SIDE = {"left": 1.0, "right": -1.0}  # thumb toward +x (left hand) or -x (right hand) in the image

# Hand model, metres, in the hand's own frame: u across the back of the hand toward the thumb,
# v along the fingers, curl into n (away from the camera: we see the backs of the hands).
_MCP_UV = np.array([[0.028, 0.085], [0.008, 0.090], [-0.012, 0.085], [-0.030, 0.075]])
_SEG_LEN = np.array([[0.040, 0.024, 0.020], [0.044, 0.028, 0.021],
                     [0.041, 0.026, 0.020], [0.032, 0.019, 0.018]])
_SPREAD = np.array([0.12, 0.0, -0.1, -0.22])  # in-plane angle of each finger, radians
_CURL = np.array([1.2, 1.5, 1.0])  # MCP, PIP, DIP bend per unit closure, radians
_THUMB_CMC = np.array([0.020, 0.022])
_THUMB_LEN = np.array([0.038, 0.030, 0.026])
_THUMB_CURL = np.array([0.3, 0.8, 1.3])
FINGER_WIDTH = np.array([0.022, 0.019, 0.020, 0.019, 0.016])  # thumb, index .. little, metres
FOREARM_WIDTH = 0.062
GLOVE_RGB = (30, 30, 34)
SLEEVE_RGB = (48, 46, 54)
KNUCKLE_RGB = (46, 46, 52)

# Image-space layout (pixels at 640x480): where each hand rests and where its objects lie.
_REST_ZONE = {"left": ((170, 210), (415, 431)), "right": ((430, 470), (415, 431))}
_OBJECT_ZONE = {"left": ((80, 290), (170, 320)), "right": ((350, 560), (170, 320))}
_OBJECT_RGB = ((220, 40, 40), (40, 90, 220), (240, 200, 30), (40, 170, 70), (240, 120, 20),
               (150, 60, 200), (20, 190, 200), (230, 80, 160))
PAD = 12  # background margin for the head sway


def hand_joints(wrist: np.ndarray, angle: np.ndarray, closure: np.ndarray,
                hand: str) -> np.ndarray:
    """(T, 21, 3) OpenPose-order joints from wrist (T, 3), in-plane angle (T,), closure (T, 5)."""
    T = wrist.shape[0]
    s = SIDE[hand]
    c, sn = np.cos(angle), np.sin(angle)
    U = np.stack([s * c, sn, np.zeros(T)], -1)  # (T, 3) toward the thumb
    V = np.stack([s * sn, -c, np.zeros(T)], -1)  # (T, 3) along the fingers (image up)
    N = np.broadcast_to(np.array([0.0, 0.0, 1.0]), (T, 3))
    local = np.zeros((T, 21, 3))  # (u, v, n) per joint
    for f in range(4):  # index .. little = joints 5-8, 9-12, 13-16, 17-20
        base = 5 + 4 * f
        local[:, base, :2] = _MCP_UV[f]
        spread = _SPREAD[f] * (1.0 - 0.6 * closure[:, f + 1])  # (T,)
        du, dv = np.sin(spread), np.cos(spread)
        phi = np.zeros(T)
        for k in range(3):
            phi = phi + _CURL[k] * closure[:, f + 1]
            step = _SEG_LEN[f, k] * np.stack([du * np.cos(phi), dv * np.cos(phi), np.sin(phi)], -1)
            local[:, base + k + 1] = local[:, base + k] + step
    local[:, 1, :2] = _THUMB_CMC
    alpha = 0.95 - 0.6 * closure[:, 0]  # opposition swings the thumb toward the fingers
    phi = np.zeros(T)
    for k in range(3):
        phi = phi + _THUMB_CURL[k] * closure[:, 0]
        step = _THUMB_LEN[k] * np.stack(
            [np.sin(alpha) * np.cos(phi), np.cos(alpha) * np.cos(phi), np.sin(phi)], -1)
        local[:, 2 + k] = local[:, 1 + k] + step
    return (wrist[:, None, :] + local[..., :1] * U[:, None] + local[..., 1:2] * V[:, None]
            + local[..., 2:] * N[:, None])


def grasp_point(joints: np.ndarray) -> np.ndarray:
    """(..., 3) where a held object sits: between the thumb, index and middle tips and the palm."""
    tips = joints[..., [4, 8, 12], :].mean(axis=-2)
    palm = joints[..., [0, 5, 9, 13, 17], :].mean(axis=-2)
    return 0.75 * tips + 0.25 * palm


def smooth_noise(rng: np.random.Generator, T: int, dims: int, width: float) -> np.ndarray:
    """(T, dims) zero-mean unit-std noise smoothed over ``width`` frames."""
    r = int(3 * width) + 1
    kernel = np.exp(-0.5 * (np.arange(-r, r + 1) / width) ** 2)
    white = rng.standard_normal((T + 2 * r, dims))
    out = np.stack([np.convolve(white[:, d], kernel, mode="same")[r:r + T]
                    for d in range(dims)], -1)  # (T, dims)
    return out / (out.std(axis=0, keepdims=True) + 1e-9)


# ------------------------------------------------------------------------------- scene
@dataclass
class SceneObject:
    """A coloured object on the table (pixel coordinates at 640x480, world = before head sway)."""

    shape: str
    """'ball', 'box', 'bottle' or 'cup'."""
    rgb: tuple[int, int, int]
    radius: float
    """Half-size, pixels."""
    hand: str | None
    """The hand that handles it, or None for a distractor that is never touched."""
    angle: float
    """In-plane orientation, radians (boxes and bottles)."""
    pos: np.ndarray
    """(T, 2) world position (x, y) per frame."""
    held: np.ndarray
    """(T,) bool, True while a hand holds it."""


def _noise_field(rng, h: int, w: int, cells: int) -> np.ndarray:
    small = rng.standard_normal((max(2, h // cells), max(2, w // cells))).astype(np.float32)
    return cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)


def scene_background(rng: np.random.Generator, scene: str, h: int = keys.CAMERA_H,
                     w: int = keys.CAMERA_W) -> np.ndarray:
    """(h + 2 PAD, w + 2 PAD, 3) uint8 RGB texture of a scene (the margin absorbs head sway)."""
    H, W = h + 2 * PAD, w + 2 * PAD
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
    fine = _noise_field(rng, H, W, 2)
    if scene == "Home":  # wooden table under a beige wall
        warp = _noise_field(rng, H, W, 60)
        grain = np.sin(2 * np.pi * (yy / 11.0 + 0.9 * warp))
        img = np.array([150, 104, 66], np.float32) + (16 * grain + 5 * fine)[..., None]
        wall = yy < 0.27 * H
        img[wall] = np.array([208, 198, 178], np.float32) + 4 * fine[wall, None]
    elif scene == "Office":  # grey desk, blue mat, light wall
        img = np.array([178, 178, 172], np.float32) + (7 * fine)[..., None]
        mat = (np.abs(xx - W / 2) < 0.36 * W) & (yy > 0.35 * H) & (yy < 0.92 * H)
        img[mat] = np.array([88, 110, 150], np.float32) + 4 * fine[mat, None]
        wall = yy < 0.25 * H
        img[wall] = np.array([192, 202, 212], np.float32) + 3 * fine[wall, None]
    elif scene == "Outdoor":  # grass with patches of soil
        patch = _noise_field(rng, H, W, 50)
        grass = np.array([92, 140, 70], np.float32) + (22 * _noise_field(rng, H, W, 6))[..., None]
        soil = np.array([146, 118, 84], np.float32) + (10 * fine)[..., None]
        mix = np.clip(patch - 0.6, 0, 1)[..., None]
        img = grass * (1 - mix) + soil * mix + (8 * fine)[..., None]
    elif scene == "Retail":  # white tiled counter under shelves of coloured products
        tile = ((xx % 48) < 2) | ((yy % 48) < 2)
        img = np.array([226, 222, 214], np.float32) + (4 * fine)[..., None]
        img[tile] = (168, 166, 160)
        shelf = yy < 0.22 * H
        bands = (xx // 26).astype(int) % len(_OBJECT_RGB)
        img[shelf] = 0.55 * np.array(_OBJECT_RGB, np.float32)[bands[shelf]] + 90
    elif scene == "Workbench":  # pegboard over a metal bench
        holes = ((xx % 24 - 12) ** 2 + (yy % 24 - 12) ** 2) < 9
        img = np.array([200, 166, 122], np.float32) + (6 * fine)[..., None]
        img[holes] = (110, 86, 62)
        bench = yy > 0.55 * H
        img[bench] = np.array([150, 156, 162], np.float32) + 6 * fine[bench, None]
    else:
        raise ValueError(f"unknown scene {scene!r}; expected one of {keys.SCENES}")
    light = 1.0 + 0.06 * _noise_field(rng, H, W, 160)  # uneven lighting
    return np.clip(img * light[..., None], 0, 255).astype(np.uint8)


def make_objects(rng: np.random.Generator, T: int) -> list[SceneObject]:
    """One or two objects per hand in its half of the table, plus untouched distractors."""
    objects: list[SceneObject] = []
    colours = rng.permutation(len(_OBJECT_RGB))
    for hand in keys.HANDS:
        for _ in range(int(rng.integers(1, 3))):
            pos = _free_spot(rng, _OBJECT_ZONE[hand], objects, 0)
            objects.append(SceneObject(
                shape=str(rng.choice(["ball", "box", "bottle", "cup"])),
                rgb=_OBJECT_RGB[colours[len(objects) % len(colours)]],
                radius=float(rng.uniform(20, 30)), hand=hand, angle=float(rng.uniform(-0.4, 0.4)),
                pos=np.tile(pos, (T, 1)), held=np.zeros(T, bool)))
    for _ in range(int(rng.integers(1, 3))):
        pos = np.array([rng.uniform(60, 580), rng.uniform(105, 150)])
        objects.append(SceneObject(
            shape=str(rng.choice(["box", "bottle"])),
            rgb=_OBJECT_RGB[colours[len(objects) % len(colours)]],
            radius=float(rng.uniform(16, 24)), hand=None, angle=float(rng.uniform(-0.4, 0.4)),
            pos=np.tile(pos, (T, 1)), held=np.zeros(T, bool)))
    return objects


def _free_spot(rng, zone, objects, t: int, away_from=None) -> np.ndarray:
    """A random point of ``zone`` clear of the objects (at frame t) and of ``away_from``."""
    (x0, x1), (y0, y1) = zone
    best = None
    for _ in range(12):
        p = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
        clear = all(np.hypot(*(p - o.pos[t])) > 70 for o in objects)
        far = away_from is None or np.hypot(*(p - away_from)) > 70
        if clear and far:
            return p
        best = p if best is None else best
    return best


# ------------------------------------------------------------------------------ motion
@dataclass
class HandMotion:
    """Where one hand is in every frame (noise-free: the detections add their own noise)."""

    wrist: np.ndarray
    """(T, 3) wrist position, head-camera frame, metres."""
    angle: np.ndarray
    """(T,) in-plane tilt toward the image centre, radians."""
    joints: np.ndarray
    """(T, 21, 3) OpenPose-order joints, head-camera frame, metres."""


def head_sway(rng: np.random.Generator, T: int, amplitude: float = 5.0) -> np.ndarray:
    """(T, 2) int pixel offset of the scene caused by head motion (|offset| <= PAD)."""
    sway = amplitude * smooth_noise(rng, T, 2, 30.0)
    return np.clip(np.rint(sway), -PAD, PAD).astype(np.int64)


def _unproject(px: np.ndarray, z: float, cam: Pinhole) -> np.ndarray:
    return np.array([(px[0] - cam.cx) * z / cam.fx, (px[1] - cam.cy) * z / cam.fy, z])


def _ramp(track: np.ndarray, start: int, limit: int, p0, p1, n: int) -> None:
    """Write a minimum-jerk move p0 -> p1 over n frames from ``start``, never at/after ``limit``."""
    stop = min(start + n, limit, track.shape[0])
    if stop > start:
        track[start:stop] = p0 + (p1 - p0) * min_jerk(n)[: stop - start, None]


class _MotionPlanner:
    """Turns one hand's event timeline into wrist motion and moves the objects it holds."""

    def __init__(self, rng, events: HandEvents, hand: str, cam: Pinhole, depth: float,
                 objects: list[SceneObject], sway: np.ndarray):
        self.rng, self.ev, self.hand, self.cam, self.depth = rng, events, hand, cam, depth
        self.objects, self.sway = objects, sway
        self.T = events.phase.shape[0]
        tilt = 0.25 + 0.12 * smooth_noise(rng, self.T, 1, 25.0)[:, 0]
        self.angle = tilt
        self.tremor = 0.0015 * smooth_noise(rng, self.T, 3, 3.0) * np.array([1.0, 1.0, 0.0])
        self.wrist = np.zeros((self.T, 3))

    def _rest(self) -> np.ndarray:
        """Where the hand rests: near its own rest spot of the episode (a person's rest pose
        is consistent), a few pixels off each time."""
        if not hasattr(self, "_home"):
            (x0, x1), (y0, y1) = _REST_ZONE[self.hand]
            self._home = np.array([self.rng.uniform(x0, x1), self.rng.uniform(y0, y1)])
        px = self._home + self.rng.normal(0.0, 4.0, 2)
        return _unproject(px, self.depth, self.cam)

    def _wrist_for(self, target_px: np.ndarray, t: int) -> np.ndarray:
        """The wrist position that puts the grasp point of frame t's pose on ``target_px``."""
        pose = hand_joints(np.zeros((1, 3)), self.angle[t:t + 1], self.ev.closure[t:t + 1],
                           self.hand)
        off = grasp_point(pose[0])
        return _unproject(target_px, self.depth + off[2], self.cam) - off

    def joints(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        sl = slice(start, self.T if stop is None else stop)
        return hand_joints(self.wrist[sl] + self.tremor[sl], self.angle[sl],
                           self.ev.closure[sl], self.hand)

    def plan(self) -> HandMotion:
        T, cur, cursor = self.T, self._rest(), 0
        mine = [o for o in self.objects if o.hand == self.hand]
        for cyc in self.ev.cycles:
            self.wrist[cursor:cyc.reach_start] = cur
            if cyc.reach_start >= T:
                cursor = T
                break
            cursor = self._cycle(cyc, cur, mine[int(self.rng.integers(len(mine)))])
            if cursor >= T:
                break
            cur = self.wrist[cursor - 1].copy()
        self.wrist[cursor:] = cur
        return HandMotion(self.wrist + self.tremor, self.angle, self.joints())

    def _cycle(self, cyc, cur: np.ndarray, obj: SceneObject) -> int:
        """Reach, hold (lift, carry), release and retract; returns the frame the cycle ends."""
        T, rng = self.T, self.rng
        tc = min(cyc.contact, T - 1)
        target = obj.pos[tc] + self.sway[tc]
        grasp = self._wrist_for(target, tc)
        _ramp(self.wrist, cyc.reach_start, T, cur, grasp, cyc.contact - cyc.reach_start)
        if cyc.contact >= T:
            return T
        hold_end = cyc.release if cyc.release is not None else T
        lift = int(rng.integers(5, 10))
        others = [o for o in self.objects if o is not obj]
        self.wrist[cyc.contact:hold_end] = grasp
        # Carries start at Poisson times (still for a geometric wait, then a 22-40 frame move),
        # so how a held hand moves does not tell how long it has held (nor when it lets go).
        pos, px, t = grasp, obj.pos[tc], cyc.contact + lift
        while (t := t + int(rng.geometric(MOVE_HAZARD)) - 1) < hold_end:
            n = int(rng.integers(22, 41))
            dest = _free_spot(rng, _OBJECT_ZONE[self.hand], others, tc, away_from=px)
            new = pos + _unproject(dest, self.depth, self.cam) - _unproject(px, self.depth, self.cam)
            self.wrist[t:hold_end] = new
            _ramp(self.wrist, t, hold_end, pos, new, n)
            pos, px, t = new, dest, t + n
        self._carry_object(obj, cyc.contact, hold_end)
        if cyc.release is None:
            return T
        if cyc.outcome == SLIP:
            drop_object(rng, obj, hold_end)
        # The hand withdraws from the first frame of the release, as it opens.
        let_go = self.wrist[hold_end - 1].copy()
        _ramp(self.wrist, hold_end, T, let_go, self._rest(), max(1, cyc.end - hold_end))
        return min(cyc.end, T)

    def _carry_object(self, obj: SceneObject, start: int, stop: int) -> None:
        """The held object sits at the hand's grasp point; it stays where it was let go."""
        if stop <= start:
            return
        gp = grasp_point(self.joints(start, stop))  # (n, 3)
        px = self.cam.project(gp)  # (n, 2)
        obj.pos[start:stop] = px - self.sway[start:stop]
        obj.held[start:stop] = True
        obj.pos[stop:] = obj.pos[stop - 1]


MOVE_HAZARD = 1.0 / 400.0  # per-frame chance that a still, holding hand starts carrying
FALL_GRAVITY = 1.2  # px / frame^2 at 640x480: a 60 px drop takes 10 frames (1/3 s)
FALL_DROP = (45.0, 85.0)  # px the object falls toward the camera (down the image)
FALL_LOWEST = 385.0  # lands above the rest zone, so it never hides under a resting hand
ROLL = {"ball": (20.0, 60.0), "bottle": (8.0, 25.0)}  # px a fallen object rolls on, by shape


def drop_object(rng: np.random.Generator, obj: SceneObject, start: int) -> None:
    """A slipped object falls from where the hand lost it (``obj.pos[start - 1]``), lands on the
    table, rolls a little when it is round, and stays there."""
    T = obj.pos.shape[0]
    p0 = obj.pos[start - 1].copy()
    drop = min(float(rng.uniform(*FALL_DROP)), max(0.0, FALL_LOWEST - p0[1]))
    n_fall = max(1, int(np.ceil(np.sqrt(2.0 * drop / FALL_GRAVITY))))
    tau = np.arange(1, n_fall + 1, dtype=np.float64)
    y = p0[1] + np.minimum(0.5 * FALL_GRAVITY * tau**2, drop)
    roll = float(rng.uniform(*ROLL.get(obj.shape, (0.0, 0.0)))) * rng.choice([-1.0, 1.0])
    n_roll = 12
    x_fall = p0[0] + 0.15 * roll * tau / n_fall  # a little sideways drift while falling
    x_roll = x_fall[-1] + 0.85 * roll * (1.0 - (1.0 - np.arange(1, n_roll + 1) / n_roll) ** 2)
    path = np.concatenate([np.stack([x_fall, y], -1),
                           np.stack([x_roll, np.full(n_roll, y[-1])], -1)])  # (n, 2)
    stop = min(start + len(path), T)
    obj.pos[start:stop] = path[: stop - start]
    obj.pos[stop:] = path[stop - start - 1] if stop > start else p0


def plan_motion(rng: np.random.Generator, events: HandEvents, hand: str, cam: Pinhole,
                depth: float, objects: list[SceneObject], sway: np.ndarray) -> HandMotion:
    """Wrist path, tilt and joints of one hand; moves the objects it grasps (in place)."""
    return _MotionPlanner(rng, events, hand, cam, depth, objects, sway).plan()


# ----------------------------------------------------------------------------- drawing
_SHIFT = 4  # sub-pixel bits for cv2 drawing
_ONE = 1 << _SHIFT
_CHAINS = ((1, 2, 3, 4), (5, 6, 7, 8), (9, 10, 11, 12), (13, 14, 15, 16), (17, 18, 19, 20))


def _bgr(rgb) -> tuple[int, int, int]:
    return (int(rgb[2]), int(rgb[1]), int(rgb[0]))


def _fx(p) -> tuple[int, int]:
    return (int(round(p[0] * _ONE)), int(round(p[1] * _ONE)))


def draw_object(img: np.ndarray, obj: SceneObject, centre: np.ndarray, angle: float) -> None:
    """Draw one object (BGR image) centred at ``centre`` pixels."""
    r, col = obj.radius, _bgr(obj.rgb)
    edge = _bgr(tuple(int(0.55 * v) for v in obj.rgb))
    light = _bgr(tuple(int(min(255, 0.5 * v + 128)) for v in obj.rgb))
    c = _fx(centre)
    aa = cv2.LINE_AA
    if obj.shape in ("ball", "cup"):
        cv2.circle(img, c, int(r * _ONE), col, -1, aa, _SHIFT)
        cv2.circle(img, c, int(r * _ONE), edge, 2, aa, _SHIFT)
        if obj.shape == "cup":
            cv2.circle(img, c, int(0.62 * r * _ONE), edge, -1, aa, _SHIFT)
        else:
            cv2.circle(img, _fx(centre - 0.35 * r), int(0.25 * r * _ONE), light, -1, aa, _SHIFT)
        return
    if obj.shape == "box":
        size = (2.0 * r, 1.4 * r)
    else:  # bottle
        size = (1.1 * r, 2.6 * r)
    box = cv2.boxPoints(((float(centre[0]), float(centre[1])), size, float(np.degrees(angle))))
    pts = np.rint(box * _ONE).astype(np.int32)
    cv2.fillConvexPoly(img, pts, col, aa, _SHIFT)
    cv2.polylines(img, [pts], True, edge, 2, aa, _SHIFT)
    if obj.shape == "bottle":
        cv2.circle(img, _fx(0.5 * (box[1] + box[2])), int(0.35 * r * _ONE), edge, -1, aa, _SHIFT)


def draw_glove(img: np.ndarray, pts: np.ndarray, px_per_m: float) -> None:
    """Draw one gloved hand and its sleeve from (21, 2) projected joints (BGR image)."""
    aa = cv2.LINE_AA
    across = pts[5] - pts[17]  # the knuckle line, toward the thumb side
    across = across / (np.hypot(*across) + 1e-9)
    down = np.array([across[1], -across[0]])
    if np.dot(down, pts[0] - pts[9]) < 0:  # point from the knuckles through the wrist
        down = -down
    elbow = pts[0] + down * 0.32 * px_per_m
    cv2.line(img, _fx(pts[0]), _fx(elbow), _bgr(SLEEVE_RGB),
             max(1, int(FOREARM_WIDTH * px_per_m)), aa, _SHIFT)
    half = 0.026 * px_per_m
    palm = np.array([pts[0] + across * half, pts[1], pts[5], pts[9], pts[13], pts[17],
                     pts[0] - across * half])
    glove = _bgr(GLOVE_RGB)
    cv2.fillPoly(img, [np.rint(palm * _ONE).astype(np.int32)], glove, aa, _SHIFT)
    cv2.circle(img, _fx(pts[0]), int(0.024 * px_per_m * _ONE), glove, -1, aa, _SHIFT)
    for d, chain in enumerate(_CHAINS):
        line = np.rint(pts[list(chain)] * _ONE).astype(np.int32)
        width = max(1, int(FINGER_WIDTH[d] * px_per_m))
        cv2.polylines(img, [line], False, glove, width, aa, _SHIFT)
    for j in (5, 9, 13, 17):  # knuckle seams: texture, still dark
        cv2.circle(img, _fx(pts[j]), int(0.005 * px_per_m * _ONE), _bgr(KNUCKLE_RGB), -1, aa,
                   _SHIFT)


class FrameRenderer:
    """Draws chest-camera frames (BGR, 480x640) of one episode's world."""

    def __init__(self, background: np.ndarray, objects: list[SceneObject], sway: np.ndarray,
                 motions: dict[str, HandMotion], cam: Pinhole):
        self.bg = cv2.cvtColor(background, cv2.COLOR_RGB2BGR)
        self.objects, self.sway, self.cam = objects, sway, cam
        self.pts = {h: cam.project(m.joints) for h, m in motions.items()}  # (T, 21, 2)
        self.scale = {h: cam.fx / m.wrist[:, 2] for h, m in motions.items()}  # (T,) px per m

    def frame(self, t: int, out: np.ndarray | None = None) -> np.ndarray:
        """Frame ``t`` (H, W, 3) BGR, drawn into ``out`` when given (saves an allocation)."""
        sx, sy = self.sway[t]
        h, w = self.bg.shape[0] - 2 * PAD, self.bg.shape[1] - 2 * PAD
        view = self.bg[PAD - sy:PAD - sy + h, PAD - sx:PAD - sx + w]
        if out is None:
            img = view.copy()
        else:
            img = out
            np.copyto(img, view)
        order = sorted(range(len(self.objects)), key=lambda k: self.objects[k].held[t])
        for k in order:  # resting objects first, held ones above them
            obj = self.objects[k]
            draw_object(img, obj, obj.pos[t] + self.sway[t], obj.angle)
        for hand in keys.HANDS:
            if hand in self.pts:
                draw_glove(img, self.pts[hand][t], float(self.scale[hand][t]))
        return img

    def wrist_view(self, img: np.ndarray, t: int, hand: str, out_hw=(48, 64)) -> np.ndarray:
        """A small crop around the wrist (the corpus's wrist cameras; content-free here)."""
        h, w = img.shape[:2]
        ch, cw = 2 * out_hw[0], 2 * out_hw[1]
        x, y = self.pts[hand][t, 0]
        x0 = int(np.clip(x - cw / 2, 0, w - cw)) if np.isfinite(x) else 0
        y0 = int(np.clip(y - ch, 0, h - ch)) if np.isfinite(y) else 0
        return cv2.resize(img[y0:y0 + ch, x0:x0 + cw], (out_hw[1], out_hw[0]),
                          interpolation=cv2.INTER_AREA)

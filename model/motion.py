"""The motion layer: where each hand and the camera go next, and the frames that follow from it.

Issue #10 measured why the tiny transformer alone cannot beat "hold frame K": under any
per-pixel loss a thin finger that may move a few pixels is erased, and most of the held frame's
error is the head's sway, which a 96x128 latent model does not resolve. The motion layer adds
what a shape-preserving forecast needs, in three learned parts:

* ``HandMotionHead``: per hand, an MLP from the observed hand track, pose and glove pressure
  (``dtwm_data.motion_features``) to the hand's image displacement at each of the 36 predicted
  frames; trained on the hand tracks of many episodes (``dtwm_model.motion_training``). With
  ``spread`` a second MLP predicts the variance of that displacement's error, and the
  ``confidence_gate`` shrinks each move by how sure the head is (a hand pasted where it does
  not go costs pixels twice: where it lands and where it was);
* ``CameraMotion``: a linear predictor of the scene's global shift (ego-motion) at each predicted
  frame from the shifts of the observed frames relative to frame K (phase correlation), with the
  residual spread of each horizon, both fitted on the training clips;
* ``layered_frames``: frame K with each hand's pixels (dark pixels in a box around its frame-K
  position) lifted out and the hole filled from earlier frames, the background shifted by the
  camera forecast and blurred by its uncertainty (the expected frame under that uncertainty),
  blended with the transformer's own frames away from the hands, and the hands pasted back
  whole at their predicted places.

Every part starts at zero (zero-initialised output layer, zero camera map), so an untrained
motion layer returns frame K exactly and the forecast is anchored on what is seen. Pure torch.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import torch
import torch.nn.functional as F

from dtwm_data import keys
from dtwm_data.config_base import ConfigBase, check_fields

from .checkpoint import MOTION_CONFIG, MOTION_FILE


@dataclass
class MotionConfig(ConfigBase):
    """The motion layer of a checkpoint (``motion.json``)."""

    history: int = 13
    """Observed frames each hand's features read (K-12 .. K)."""
    horizon: int = keys.PREDICT_FRAMES
    """Predicted frames."""
    hidden: int = 256
    """Width of the hand head's two hidden layers."""
    touch: bool = True
    """Whether the hand head reads the glove (False: the vision-only ablation)."""
    camera_past: int = 12
    """Observed frames before K whose shift relative to K the camera forecast reads."""
    camera_max_shift: float = 0.03
    """A measured shift larger than this share of the frame is a failed measurement (the
    correlation locked onto a moving hand or object): such training windows are dropped, and
    at prediction the camera is then held."""
    hand_box: float = 0.1875
    """Half side of the box around a hand's frame-K position that holds its pixels, as a share
    of the frame height (60 px at 320 rows)."""
    hand_max_luma: float = 64.0
    """A pixel in the box belongs to the hand when its mean RGB is below this (the gloves are
    dark; the evaluation's silhouette threshold)."""
    guard: float = 0.028
    """Side of the square that dilates the hand regions (at frame K and where predicted) before
    the transformer's frames are blended in, as a share of the frame height."""
    camera_blur: float = 0.5
    """Gaussian blur of the shifted background, in units of the camera forecast's residual spread
    at each horizon (0: sharp)."""
    model_blend: float = 0.5
    """Share of the transformer's frames in the output away from the hands (0: the layered frames
    only)."""
    spread: bool = True
    """Whether the hand head also predicts how far off its displacement may be: a second MLP,
    fitted after the mean by Gaussian likelihood of the mean's errors, gives the expected squared
    error at each predicted frame."""
    confidence_gate: float = 1.0
    """A predicted move m at a frame is scaled by |m|^2 / (|m|^2 + confidence_gate * E|error|^2),
    so a move the head is unsure of shrinks toward the held hand: a hand pasted at a wrong place
    costs pixels twice, where it is and where it was (0: every move as predicted; needs
    ``spread``). At 1 the gain is the move's signal-to-noise ratio over itself plus one (the
    Wiener gain); chosen on the development clips (docs/results/default_model/motion_dev)."""

    def __post_init__(self):
        check_fields(self, {
            "history": (self.history >= 5, "must be >= 5"),
            "horizon": (self.horizon >= 1, "must be >= 1"),
            "hidden": (self.hidden >= 1, "must be >= 1"),
            "camera_past": (self.camera_past >= 1, "must be >= 1"),
            "camera_max_shift": (0.0 < self.camera_max_shift <= 0.5, "must lie in (0, 0.5]"),
            "hand_box": (0.0 < self.hand_box <= 1.0, "must lie in (0, 1]"),
            "hand_max_luma": (0.0 < self.hand_max_luma < 255.0, "must lie in (0, 255)"),
            "guard": (0.0 <= self.guard <= 0.5, "must lie in [0, 0.5]"),
            "camera_blur": (self.camera_blur >= 0.0, "must be >= 0"),
            "model_blend": (0.0 <= self.model_blend <= 1.0, "must lie in [0, 1]"),
            "confidence_gate": (self.confidence_gate >= 0.0 and (self.spread or not self.confidence_gate),
                                "must be >= 0, and 0 unless spread is true"),
        })


def _mlp(num_features: int, hidden: int, out: int) -> torch.nn.Sequential:
    net = torch.nn.Sequential(
        torch.nn.Linear(num_features, hidden), torch.nn.GELU(),
        torch.nn.Linear(hidden, hidden), torch.nn.GELU(), torch.nn.Linear(hidden, out))
    torch.nn.init.zeros_(net[-1].weight)  # untrained: no motion (the held frame), unit spread
    torch.nn.init.zeros_(net[-1].bias)
    return net


SPREAD_UNIT = 0.1
"""The spread net's log variance is in units of SPREAD_UNIT (normalised displacement), the scale
the mean's loss also uses, so its outputs sit near 0."""


class HandMotionHead(torch.nn.Module):
    """(N, features) -> (N, horizon, 2) normalised (dy, dx) displacement from frame K; with
    ``cfg.spread`` also its expected squared error (N, horizon)."""

    def __init__(self, num_features: int, cfg: MotionConfig):
        super().__init__()
        self.cfg = cfg
        self.register_buffer("mean", torch.zeros(num_features))
        self.register_buffer("std", torch.ones(num_features))
        self.net = _mlp(num_features, cfg.hidden, cfg.horizon * 2)
        self.spread_net = _mlp(num_features, cfg.hidden, cfg.horizon) if cfg.spread else None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net((x - self.mean) / self.std).view(x.shape[0], self.cfg.horizon, 2)

    def log_variance(self, x: torch.Tensor) -> torch.Tensor:
        """(N, horizon) log variance of each axis's error, in SPREAD_UNIT^2."""
        if self.spread_net is None:
            raise ValueError("this motion layer has no spread head (motion.json: spread false)")
        return self.spread_net((x - self.mean) / self.std)

    def expected_error(self, x: torch.Tensor) -> torch.Tensor:
        """(N, horizon) expected squared error |error|^2 of the displacement (both axes)."""
        return 2.0 * self.log_variance(x).exp() * SPREAD_UNIT ** 2

    def move(self, x: torch.Tensor) -> torch.Tensor:
        """The displacement to apply (N, horizon, 2): the mean, shrunk by the confidence gate."""
        mu = self(x)
        if not self.cfg.confidence_gate:
            return mu
        m2 = (mu ** 2).sum(-1)
        gain = m2 / (m2 + self.cfg.confidence_gate * self.expected_error(x)).clamp_min(1e-12)
        return mu * gain[..., None]


class CameraMotion(torch.nn.Module):
    """Past shifts (camera_past, 2) relative to frame K -> future shifts (horizon, 2), same
    units, with the fitted residual spread (horizon, 2). One linear map per axis, no bias: a
    shift measured in any unit forecasts in that unit."""

    def __init__(self, cfg: MotionConfig):
        super().__init__()
        self.register_buffer("weight", torch.zeros(cfg.camera_past, cfg.horizon))
        self.register_buffer("spread", torch.zeros(cfg.horizon, 2))

    def forward(self, past: torch.Tensor) -> torch.Tensor:
        return (past.T.to(self.weight) @ self.weight).T  # (horizon, 2)


# ------------------------------------------------------------------------ measurement
def _hann(h: int, w: int, device) -> torch.Tensor:
    return torch.outer(torch.hann_window(h, periodic=False, device=device),
                       torch.hann_window(w, periodic=False, device=device))


def _subpixel(r: torch.Tensor, i: int, axis: int) -> float:
    n = r.shape[axis]
    a, b, c = (float(r.select(axis, (i + d) % n)) for d in (-1, 0, 1))
    den = a - 2 * b + c
    return 0.0 if abs(den) < 1e-12 else 0.5 * (a - c) / den


def phase_shifts(frames: torch.Tensor, ref: int, others: range) -> torch.Tensor:
    """Global shift of each frame in ``others`` relative to frame ``ref`` by phase correlation.

    frames (F, H, W) float grey; returns (len(others), 2) normalised (dy, dx): content at
    (y, x) in frame ``ref`` sits near (y + dy * H, x + dx * W) in the other frame.
    """
    f, h, w = frames.shape
    win = _hann(h, w, frames.device)
    spec = torch.fft.rfft2(frames * win)
    out = torch.zeros(len(others), 2)
    for n, j in enumerate(others):
        cross = spec[j] * spec[ref].conj()
        r = torch.fft.irfft2(cross / cross.abs().clamp_min(1e-9), s=(h, w))
        i = int(torch.argmax(r))
        iy, ix = divmod(i, w)
        dy = iy + _subpixel(r[:, ix], iy, 0)
        dx = ix + _subpixel(r[iy], ix, 0)
        out[n, 0] = (dy if dy <= h / 2 else dy - h) / h
        out[n, 1] = (dx if dx <= w / 2 else dx - w) / w
    return out


def grey(video: torch.Tensor) -> torch.Tensor:
    """(3, F, H, W) in [-1, 1] -> (F, H, W) grey."""
    return video.mean(0)


# ------------------------------------------------------------------------ composition
def _dark(frame: torch.Tensor, cfg: MotionConfig) -> torch.Tensor:
    """(3, H, W) in [-1, 1] -> (H, W) bool: the pixels dark enough to be a glove."""
    return (frame.mean(0) + 1.0) * 127.5 < cfg.hand_max_luma


def hand_masks(frame: torch.Tensor, centroids, valid, cfg: MotionConfig) -> list[torch.Tensor]:
    """Frame K (3, H, W) in [-1, 1] -> per hand a (H, W) bool mask of its dark pixels inside
    the box around its normalised (y, x) centroid; empty where the hand is not valid."""
    _, h, w = frame.shape
    dark = _dark(frame, cfg)
    half = cfg.hand_box * h
    masks = []
    for (cy, cx), ok in zip(centroids, valid):
        m = torch.zeros(h, w, dtype=torch.bool, device=frame.device)
        if ok:
            y0, y1 = int(max(0, cy * h - half)), int(min(h, cy * h + half))
            x0, x1 = int(max(0, cx * w - half)), int(min(w, cx * w + half))
            m[y0:y1, x0:x1] = dark[y0:y1, x0:x1]
        masks.append(m)
    return masks


def fill_behind(video: torch.Tensor, k: int, hole: torch.Tensor, cfg: MotionConfig) -> torch.Tensor:
    """Frame K with the ``hole`` pixels taken from the latest earlier frame where they were not
    dark (the background a hand uncovers). Pixels never seen uncovered keep frame K, so a moved
    hand also stays, faintly doubled, where it was: a hedge the hand metrics reward. Filling
    them with the surrounding background instead (normalised convolution) measured on the
    development clips (seed 1, 24): PSNR +0.55 vs +0.36 dB over the held frame, both intervals
    across 0, but hand IoU +0.038 [-0.026, +0.098] vs +0.078 [+0.033, +0.125] and hand position
    -2.9 vs -5.1 px, so it is not used."""
    base = video[:, k].clone()
    todo = hole.clone()
    for j in range(k - 1, -1, -1):
        if not todo.any():
            break
        ok = todo & ~_dark(video[:, j], cfg)
        base[:, ok] = video[:, j][:, ok]
        todo &= ~ok
    return base


def shift_frames(frame: torch.Tensor, shifts: torch.Tensor) -> torch.Tensor:
    """(3, H, W) moved by each of ``shifts`` (T, 2) normalised (dy, dx) -> (T, 3, H, W), in one
    bilinear ``grid_sample`` with borders repeated."""
    n = shifts.shape[0]
    theta = torch.zeros(n, 2, 3, dtype=frame.dtype, device=frame.device)
    theta[:, 0, 0] = theta[:, 1, 1] = 1.0
    theta[:, 0, 2] = -2.0 * shifts[:, 1].to(frame)  # grid_sample's x spans [-1, 1]: 2 per width
    theta[:, 1, 2] = -2.0 * shifts[:, 0].to(frame)
    grid = F.affine_grid(theta, (n, *frame.shape), align_corners=False)
    return F.grid_sample(frame[None].expand(n, -1, -1, -1), grid, mode="bilinear",
                         padding_mode="border", align_corners=False)


def blur_frames(frames: torch.Tensor, sigmas: torch.Tensor) -> torch.Tensor:
    """(T, 3, H, W) each blurred by its own sigma (T,) in pixels, one batched FFT; the frames
    are padded by repetition first so the transform's wrap-around never reaches them."""
    wide = sigmas >= 0.3  # the rest stay sharp (a blur below 0.3 px is not visible)
    if not bool(wide.any()):
        return frames
    if not bool(wide.all()):
        out = frames.clone()
        out[wide] = blur_frames(frames[wide], sigmas[wide])
        return out
    _, _, h, w = frames.shape
    r = int(3 * float(sigmas.max()) + 1)
    pad = F.pad(frames, (r, r, r, r), mode="replicate")
    hp, wp = pad.shape[-2:]
    fy = torch.fft.fftfreq(hp, device=frames.device)[:, None]
    fx = torch.fft.rfftfreq(wp, device=frames.device)[None, :]
    s2 = (sigmas.to(frames) ** 2)[:, None, None, None]
    gain = torch.exp(-2.0 * torch.pi ** 2 * s2 * (fy ** 2 + fx ** 2))  # (T, 1, hp, wp/2+1)
    out = torch.fft.irfft2(torch.fft.rfft2(pad) * gain, s=(hp, wp))
    return out[..., r:r + h, r:r + w]


def _moved_pixels(mask: torch.Tensor, shift: torch.Tensor, h: int, w: int):
    """Where a mask's pixels land under per-frame shifts (T, 2) normalised: (frame index, y, x)
    of the landing pixels inside the frame, and the source (y, x) of each."""
    ys, xs = torch.nonzero(mask, as_tuple=True)
    dy = torch.round(shift[:, 0] * h).long()[:, None]
    dx = torch.round(shift[:, 1] * w).long()[:, None]
    ny, nx = ys[None] + dy, xs[None] + dx  # (T, N)
    keep = (ny >= 0) & (ny < h) & (nx >= 0) & (nx < w)
    t = torch.arange(shift.shape[0], device=mask.device)[:, None].expand_as(ny)
    return t[keep], ny[keep], nx[keep], ys[None].expand_as(ny)[keep], xs[None].expand_as(nx)[keep]


def layered_frames(video: torch.Tensor, k: int, masks: list[torch.Tensor], hand_shift: torch.Tensor,
                   camera_shift: torch.Tensor, camera_spread: torch.Tensor, cfg: MotionConfig,
                   model_frames: torch.Tensor | None = None) -> torch.Tensor:
    """The motion layer's frames (3, horizon, H, W) in [-1, 1].

    video (3, >= K+1, H, W) observed frames; masks per hand at frame K; hand_shift (2, horizon,
    2) and camera_shift (horizon, 2) normalised (dy, dx) from frame K; camera_spread (horizon,
    2) the forecast's residual spread; model_frames (3, horizon, H, W) the transformer's frames
    at the same size, blended in with ``cfg.model_blend`` away from the hands.
    """
    _, _, h, w = video.shape
    n = camera_shift.shape[0]
    frame_k = video[:, k]
    hole = torch.zeros(h, w, dtype=torch.bool, device=video.device)
    for m in masks:
        hole |= m
    base = fill_behind(video, k, hole, cfg) if hole.any() else frame_k
    if bool((camera_shift == 0).all()):  # bilinear resampling is not an exact identity
        out = base[None].repeat(n, 1, 1, 1)
    else:
        out = shift_frames(base, camera_shift)
    sigmas = cfg.camera_blur * (camera_spread[:, 0] * h + camera_spread[:, 1] * w) / 2
    out = blur_frames(out, sigmas)
    moved = [_moved_pixels(m, hand_shift[i], h, w) for i, m in enumerate(masks)]
    if model_frames is not None and cfg.model_blend > 0:
        guard = hole[None].repeat(n, 1, 1)
        for t, ny, nx, _, _ in moved:
            guard[t, ny, nx] = True
        side = int(round(cfg.guard * h)) | 1
        if side > 1:  # a square dilation as two 1-D passes: 2 side instead of side^2 per pixel
            g = F.max_pool2d(guard[:, None].float(), (1, side), stride=1, padding=(0, side // 2))
            guard = F.max_pool2d(g, (side, 1), stride=1, padding=(side // 2, 0))[:, 0] > 0
        mixed = (1 - cfg.model_blend) * out + cfg.model_blend * model_frames.permute(1, 0, 2, 3)
        out = torch.where(guard[:, None], out, mixed)
    for t, ny, nx, sy, sx in moved:  # hands last, whole, over everything
        out[t, :, ny, nx] = frame_k[:, sy, sx].T
    return out.permute(1, 0, 2, 3)


# ------------------------------------------------------------------------ the layer
class MotionLayer(torch.nn.Module):
    """Hand head + camera forecast of one checkpoint (``motion.safetensors`` + ``motion.json``)."""

    def __init__(self, cfg: MotionConfig, num_features: int):
        super().__init__()
        self.cfg = cfg
        self.num_features = int(num_features)
        self.hands = HandMotionHead(self.num_features, cfg)
        self.camera = CameraMotion(cfg)

    def save(self, folder: str | Path, meta: dict | None = None) -> None:
        from .checkpoint import _save_tensors

        folder = Path(folder)
        doc = {"config": self.cfg.to_dict(), "num_features": self.num_features, **(meta or {})}
        (folder / MOTION_CONFIG).write_text(json.dumps(doc, indent=2) + "\n")
        _save_tensors(self.state_dict(), folder / MOTION_FILE)

    @classmethod
    def load(cls, folder: str | Path) -> "MotionLayer":
        from .checkpoint import read_safetensors

        folder = Path(folder)
        path = folder / MOTION_CONFIG
        try:
            doc = json.loads(path.read_text())
            # a layer written before the spread head existed has none (and no gate)
            legacy = {"spread": False, "confidence_gate": 0.0}
            layer = cls(MotionConfig.from_dict({**legacy, **doc["config"]}), int(doc["num_features"]))
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"{path}: unreadable motion layer config ({exc})") from exc
        state = read_safetensors(folder / MOTION_FILE)
        try:
            layer.load_state_dict(state)
        except RuntimeError as exc:
            raise ValueError(f"{folder / MOTION_FILE}: does not match {path} ({exc})") from exc
        return layer.eval().requires_grad_(False)


def has_motion(folder: str | Path) -> bool:
    return (Path(folder) / MOTION_FILE).is_file() and (Path(folder) / MOTION_CONFIG).is_file()

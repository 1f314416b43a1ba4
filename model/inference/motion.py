"""The motion layer: where each hand and the camera go next, and the frames that follow from it.

Why the tiny transformer alone cannot beat "hold frame K": under any per-pixel loss a thin
finger that may move a few pixels is erased, and most of the held frame's
error is the head's sway, which a 96x128 latent model does not resolve. The motion layer adds
what a shape-preserving forecast needs, in three learned parts:

* ``HandMotionHead``: per hand, an MLP from the observed hand track, pose and glove pressure
  (``dtwm_data.motion_features``) to the hand's image displacement at each of the 36 predicted
  frames; trained on the hand tracks of many episodes (``dtwm_model.training.motion_training``). With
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
motion layer returns frame K exactly and the forecast is anchored on what is seen. Torch, and
OpenCV for the measurement's grey resize, the blur and the guard's dilation.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch
import torch.nn.functional as F

from dtwm_data import keys
from dtwm_data.config_base import ConfigBase, at_least, check_fields, within
from dtwm_model.checkpoint import MOTION_CONFIG, MOTION_FILE, VISION_CONFIG, VISION_FILE, read_safetensors, save_tensors
from dtwm_model.network.inputs import frames_to_tensor

# VISION_CONFIG / VISION_FILE: the vision-only twin of a checkpoint's motion layer (its hand head
# reads no glove), what ``tactile_scale=0`` predicts with, so no touch enters the prediction anywhere.


FILLS = ("frame_k", "inpaint")
"""``MotionConfig.fill_unseen``: how the never-uncovered pixels behind a moved hand are filled."""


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
    camera_context: int = 0
    """Older frames, before the observed window, whose shifts a second camera forecast also
    reads when the input carries them (``ObservedWindow.context``: the node keeps them, 49-frame
    clips do not): camera_past + camera_context past shifts. The head's sway is smooth over
    about 40 frames, so a longer past pins its course (36 measured on the development clips).
    Off by default: with it the node's p90 latency on 2 CPU cores is 0.71 s instead of 0.57 s
    (0: no second map)."""
    camera_measure_rows: int = 240
    """Rows of the grey frames the global shifts are measured on, in training and at prediction
    alike (smaller frames as they are): at the model's 96 rows a sway of a pixel or two is near
    the measurement's own error. 0: at the predicted frames' size (layers before this)."""
    camera_repair: float = 0.003
    """A measured shift farther than this (share of the frame) from its 5-frame running median
    is replaced by the median (``repair_outliers``; 0: none)."""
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
    fill_unseen: str = "inpaint"
    """What fills the pixels behind a hand that no earlier frame showed uncovered: 'inpaint'
    fills them from the surrounding background (OpenCV's Telea inpainting, ``inpaint_radius``):
    no ghost hand; 'frame_k' keeps frame K there, so a moved hand also stays, faintly doubled,
    where it was (a hedge the hand metrics reward, model audit 2026-12-23; what every layer
    written before the field reads as). Measured with the bundled layer on 19 held-out clips
    (docs/results/anchored_pilot/fill_summary.json), inpaint - frame_k: PSNR +0.11 [+0.03,
    +0.20] dB, MSE -18.7 [-31.8, -7.0], SSIM +0.0008 [0, +0.0016], but hand IoU -0.023 [-0.040,
    -0.008] and area ratio 0.90 -> 0.82: the ghost's pixels counted as hand."""
    inpaint_radius: float = 0.0125
    """Neighbourhood of the 'inpaint' fill, as a share of the frame height (4 px at 320 rows)."""
    spread: bool = True
    """Whether the hand head also predicts how far off its displacement may be: a second MLP,
    fitted after the mean by Gaussian likelihood of the mean's errors, gives the expected squared
    error at each predicted frame."""
    confidence_gate: float = 1.0
    """A predicted move m at a frame is scaled by |m|^2 / (|m|^2 + confidence_gate * E|error|^2),
    so a move the head is unsure of shrinks toward the held hand: a hand pasted at a wrong place
    costs pixels twice, where it is and where it was (0: every move as predicted; needs
    ``spread``). At 1 the gain is the move's signal-to-noise ratio over itself plus one (the
    Wiener gain); chosen on the development clips."""

    def __post_init__(self):
        check_fields(self, {
            **at_least(self, 5, "history"), **at_least(self, 1, "horizon", "hidden", "camera_past"),
            **at_least(self, 0, "camera_context"),
            "camera_measure_rows": (self.camera_measure_rows == 0 or self.camera_measure_rows >= 16,
                                    "must be 0 or >= 16"),
            **at_least(self, 0, "camera_repair"),
            **within(self, 0, 0.5, "camera_max_shift", closed="right"),
            **within(self, 0, 1, "hand_box", closed="right"),
            **within(self, 0, 255, "hand_max_luma", closed="neither"),
            **within(self, 0, 0.5, "guard"), **at_least(self, 0, "camera_blur"),
            **within(self, 0, 1, "model_blend"),
            "fill_unseen": (self.fill_unseen in FILLS, f"must be one of {FILLS}"),
            **within(self, 0, 0.5, "inpaint_radius", closed="right"),
            "confidence_gate": (self.confidence_gate >= 0.0 and (self.spread or not self.confidence_gate),
                                "must be >= 0, and 0 unless spread is true"),
        })

    @property
    def camera_lengths(self) -> list[int]:
        """Past lengths of the camera forecast's maps, shortest first: camera_past and, with
        ``camera_context``, camera_past + camera_context."""
        return [self.camera_past] + ([self.camera_past + self.camera_context] if self.camera_context else [])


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
        return self._mean_of(self._normed(x))

    def log_variance(self, x: torch.Tensor) -> torch.Tensor:
        """(N, horizon) log variance of each axis's error, in SPREAD_UNIT^2."""
        return self._log_variance_of(self._normed(x))

    def expected_error(self, x: torch.Tensor) -> torch.Tensor:
        """(N, horizon) expected squared error |error|^2 of the displacement (both axes)."""
        return 2.0 * self.log_variance(x).exp() * SPREAD_UNIT ** 2

    def move(self, x: torch.Tensor) -> torch.Tensor:
        """The displacement to apply (N, horizon, 2): the mean, shrunk by the confidence gate."""
        z = self._normed(x)  # both nets read the same standardised features
        mu = self._mean_of(z)
        if not self.cfg.confidence_gate:
            return mu
        m2 = (mu ** 2).sum(-1)
        expected = 2.0 * self._log_variance_of(z).exp() * SPREAD_UNIT ** 2
        gain = m2 / (m2 + self.cfg.confidence_gate * expected).clamp_min(1e-12)
        return mu * gain[..., None]

    def _normed(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.mean) / self.std

    def _mean_of(self, z: torch.Tensor) -> torch.Tensor:
        return self.net(z).view(z.shape[0], self.cfg.horizon, 2)

    def _log_variance_of(self, z: torch.Tensor) -> torch.Tensor:
        if self.spread_net is None:
            raise ValueError("this motion layer has no spread head (motion.json: spread false)")
        return self.spread_net(z)


class CameraMotion(torch.nn.Module):
    """Past shifts (P, 2) relative to frame K -> future shifts (horizon, 2), same units, with
    the fitted residual spread (horizon, 2). One linear map per past length P (camera_past and,
    with ``camera_context``, camera_past + camera_context), shared by both axes, no bias: a
    shift measured in any unit forecasts in that unit."""

    def __init__(self, cfg: MotionConfig):
        super().__init__()
        self.lengths = cfg.camera_lengths
        for n, p in enumerate(self.lengths):
            self.register_buffer(self._name("weight", n), torch.zeros(p, cfg.horizon))
            self.register_buffer(self._name("spread", n), torch.zeros(cfg.horizon, 2))

    @staticmethod
    def _name(kind: str, n: int) -> str:
        return kind if n == 0 else f"{kind}_long"  # "weight"/"spread": the names before the long map

    def maps(self, past_len: int) -> tuple[torch.Tensor, torch.Tensor]:
        """(weight (P, horizon), spread (horizon, 2)) of the map that reads ``past_len`` shifts."""
        if past_len not in self.lengths:
            raise ValueError(f"no camera forecast reads {past_len} past shifts (have {self.lengths})")
        n = self.lengths.index(past_len)
        return getattr(self, self._name("weight", n)), getattr(self, self._name("spread", n))

    def forward(self, past: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """past (P, 2) -> (future shifts (horizon, 2), their residual spread (horizon, 2))."""
        weight, spread = self.maps(past.shape[0])
        return (past.T.to(weight) @ weight).T, spread


# ------------------------------------------------------------------------ measurement
def _hann(h: int, w: int, device) -> torch.Tensor:
    return torch.outer(torch.hann_window(h, periodic=False, device=device),
                       torch.hann_window(w, periodic=False, device=device))


def phase_spectra(frames: torch.Tensor) -> torch.Tensor:
    """(F, H, W) grey -> the windowed spectra :func:`shifts_from_spectra` correlates, each bin
    scaled to unit magnitude once per frame (so a pair's cross-power spectrum is already
    normalised: |a b*| = 1)."""
    spec = torch.fft.rfft2(frames * _hann(*frames.shape[-2:], frames.device))
    return spec * spec.abs().clamp_min(1e-9).reciprocal()


def _subpixel(a: torch.Tensor, b: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
    """Vertex offset of the parabola through (-1, a), (0, b), (1, c)."""
    den = a - 2 * b + c
    return torch.where(den.abs() < 1e-12, torch.zeros_like(den), 0.5 * (a - c) / den.where(den != 0, 1.0))


def shifts_from_spectra(spec: torch.Tensor, hw: tuple[int, int], ref: int, others) -> torch.Tensor:
    """Phase correlation of spectra ``spec[others]`` against ``spec[ref]`` (all pairs at once)."""
    h, w = hw
    idx = torch.as_tensor(list(others), dtype=torch.long)
    out = torch.zeros(len(idx), 2)
    if not len(idx):
        return out
    r = torch.fft.irfft2(spec[idx] * spec[ref].conj(), s=(h, w))  # (N, H, W)
    best = r.flatten(1).argmax(1)
    iy, ix = best // w, best % w
    n = torch.arange(len(idx))
    dy = iy + _subpixel(r[n, (iy - 1) % h, ix], r[n, iy, ix], r[n, (iy + 1) % h, ix])
    dx = ix + _subpixel(r[n, iy, (ix - 1) % w], r[n, iy, ix], r[n, iy, (ix + 1) % w])
    out[:, 0] = torch.where(dy <= h / 2, dy, dy - h) / h
    out[:, 1] = torch.where(dx <= w / 2, dx, dx - w) / w
    return out


def phase_shifts(frames: torch.Tensor, ref: int, others) -> torch.Tensor:
    """Global shift of each frame in ``others`` relative to frame ``ref`` by phase correlation.

    frames (F, H, W) float grey; returns (len(others), 2) normalised (dy, dx): content at
    (y, x) in frame ``ref`` sits near (y + dy * H, x + dx * W) in the other frame.
    """
    return shifts_from_spectra(phase_spectra(frames), tuple(frames.shape[-2:]), ref, others)


def repair_outliers(shifts: torch.Tensor, k: int, limit: float) -> torch.Tensor:
    """(N, 2) shifts relative to frame K (row ``k`` of the series is K itself, zero, and is not in
    ``shifts``) with each measurement farther than ``limit`` from its 5-frame running median
    replaced by that median: the sway is smooth, so a lone jump is the correlation locking onto
    a moving hand, not the camera. 0: no repair."""
    if not limit or len(shifts) < 4:
        return shifts
    series = torch.cat([shifts[:k], torch.zeros(1, 2), shifts[k:]])  # (N + 1, 2)
    padded = torch.cat([series[:1].expand(2, 2), series, series[-1:].expand(2, 2)])
    median = padded.unfold(0, 5, 1).median(-1).values  # (N + 1, 2)
    fixed = torch.where((series - median).abs() > limit, median, series)
    return torch.cat([fixed[:k], fixed[k + 1:]])


def grey(video: torch.Tensor) -> torch.Tensor:
    """(3, F, H, W) in [-1, 1] -> (F, H, W) grey."""
    return video.mean(0)


def measure_grey(frames, cfg: MotionConfig, out_hw: tuple[int, int]) -> torch.Tensor:
    """F frames (an (F, H, W, 3) array or a sequence of (H, W, 3)), uint8 RGB -> (F, h, w) grey
    in [-1, 1] at the size the camera's shifts are measured at: ``cfg.camera_measure_rows`` rows
    (frames no taller as they are), or with 0 the predicted frames' ``out_hw`` and the channel
    mean (layers fitted before the field)."""
    h, w = np.shape(frames[0])[:2]
    rows = cfg.camera_measure_rows
    if not rows:
        return grey(frames_to_tensor(np.asarray(frames), tuple(out_hw)))
    size = (w, h) if h <= rows else (max(1, round(w * rows / h)), rows)
    # luma of uint8 frames, then one resize per frame: a third of the work of resizing RGB
    g = np.stack([cv2.resize(cv2.cvtColor(np.ascontiguousarray(f), cv2.COLOR_RGB2GRAY), size,
                             interpolation=cv2.INTER_AREA) for f in frames])
    return torch.from_numpy(g).float().div_(127.5).sub_(1.0)


def camera_forecast(layer: "MotionLayer", shifts: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor] | None:
    """The camera forecast from ``shifts`` (P, 2): each observed frame's shift relative to
    frame K, oldest first, P >= camera_past. Lone outliers are repaired first; then the longest
    map the shifts cover whose window was measured cleanly (every |shift| <= camera_max_shift)
    forecasts; None: none (camera held)."""
    shifts = repair_outliers(shifts, len(shifts), layer.cfg.camera_repair)
    for p in sorted(layer.camera.lengths, reverse=True):
        past = shifts[-p:]
        if past.shape[0] == p and float(past.abs().max()) <= layer.cfg.camera_max_shift:
            return layer.camera(past)
    return None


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
    dark (the background a hand uncovers). Pixels never seen uncovered are inpainted from the
    surrounding background with ``cfg.fill_unseen = 'inpaint'`` (``inpaint_unseen``); with
    'frame_k' they keep frame K, so a moved hand also stays, faintly doubled, where it was: a
    hedge the hand metrics reward. Filling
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
    if cfg.fill_unseen == "inpaint" and bool(todo.any()):
        base = inpaint_unseen(base, todo, max(1.0, cfg.inpaint_radius * base.shape[1]))
    return base


def inpaint_unseen(frame: torch.Tensor, hole: torch.Tensor, radius: float) -> torch.Tensor:
    """(3, H, W) in [-1, 1] with the ``hole`` (H, W) bool pixels filled from their surroundings
    (OpenCV's Telea inpainting, ``radius`` px); the other pixels are returned unchanged."""
    rgb = frame.permute(1, 2, 0).add(1.0).mul(127.5).round().clamp(0, 255).to(torch.uint8).cpu().numpy()
    mask = hole.cpu().numpy().astype(np.uint8)
    filled = cv2.inpaint(np.ascontiguousarray(rgb), mask, float(radius), cv2.INPAINT_TELEA)
    fill = torch.from_numpy(filled).to(frame.device).permute(2, 0, 1).float().div(127.5).sub(1.0)
    return torch.where(hole[None], fill.to(frame.dtype), frame)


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


def blur_frames(frames: torch.Tensor, sigmas: torch.Tensor, inplace: bool = False) -> torch.Tensor:
    """(T, 3, H, W) float32 each blurred by its own sigma (T,) in pixels, borders repeated.

    OpenCV's separable Gaussian, one plane at a time: at 192x256 it took 3 ms where the batched
    FFT it replaced took 33, and at the camera's 480x640 about a quarter of the FFT's time, so
    frames above the model resolution cost little more than their pixels. ``inplace`` (a
    contiguous float32 CPU tensor the caller owns): each plane is blurred into a one-plane
    buffer and copied back, the same values without a second copy of every frame."""
    wide = sigmas >= 0.3  # the rest stay sharp (a blur below 0.3 px is not visible)
    if not bool(wide.any()):
        return frames
    src = frames.detach().float().cpu().contiguous()
    own = inplace and src.data_ptr() == frames.data_ptr()
    out = src if own else src.clone()
    a, b = src.numpy(), out.numpy()
    plane = np.empty(a.shape[2:], a.dtype) if own else None
    for t in torch.nonzero(wide)[:, 0].tolist():
        s = float(sigmas[t])
        side = 2 * int(3 * s + 1) + 1  # beyond +-3 sigma the kernel is about 1% of its peak
        for c in range(a.shape[1]):
            dst = plane if own else b[t, c]
            cv2.GaussianBlur(a[t, c], (side, side), s, dst=dst, borderType=cv2.BORDER_REPLICATE)
            if own:
                b[t, c] = plane
    return out.to(frames)


def dilate_masks(masks: torch.Tensor, side: int) -> torch.Tensor:
    """(T, H, W) bool, each grown by a ``side`` x ``side`` square (a max filter that never
    reaches past the border), OpenCV per frame: at 192x256 the two ``max_pool2d`` passes it
    replaced took 18 ms of a prediction."""
    if side <= 1:
        return masks
    kernel = np.ones((side, side), np.uint8)
    planes = masks.cpu().numpy().astype(np.uint8)
    grown = np.stack([cv2.dilate(m, kernel) for m in planes])
    return torch.from_numpy(grown > 0).to(masks.device)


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


BLEND_CHUNK = 8
"""Frames blended at a time by :func:`layered_frames` (8 at 144x192: ~3 MB per temporary)."""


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
    # `out` is this function's own from here on, so the blur and the blend work in place
    # (the same values; at the output size each copy saved is a whole horizon of frames)
    out = blur_frames(out, sigmas, inplace=True)
    moved = [_moved_pixels(m, hand_shift[i], h, w) for i, m in enumerate(masks)]
    if model_frames is not None and cfg.model_blend > 0:
        guard = hole[None].repeat(n, 1, 1)
        for t, ny, nx, _, _ in moved:
            guard[t, ny, nx] = True
        guard = dilate_masks(guard, int(round(cfg.guard * h)) | 1)
        # BLEND_CHUNK frames at a time: a few frames of temporaries, not a horizon of them,
        # and few torch calls (in the node each may wait for the interpreter lock)
        for t in range(0, n, BLEND_CHUNK):
            span = slice(t, t + BLEND_CHUNK)
            mixed = model_frames[:, span].permute(1, 0, 2, 3) * cfg.model_blend
            mixed.add_(out[span] * (1 - cfg.model_blend))  # b * model + (1 - b) * out, either order
            torch.where(guard[span, None], out[span], mixed, out=out[span])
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

    def save(self, folder: str | Path, meta: dict | None = None, twin: bool = False) -> None:
        """Into ``folder`` (``twin``: as the vision-only twin's files)."""
        folder = Path(folder)
        config, weights = (VISION_CONFIG, VISION_FILE) if twin else (MOTION_CONFIG, MOTION_FILE)
        doc = {"config": self.cfg.to_dict(), "num_features": self.num_features, **(meta or {})}
        (folder / config).write_text(json.dumps(doc, indent=2) + "\n")
        save_tensors(self.state_dict(), folder / weights)

    @classmethod
    def load(cls, folder: str | Path, twin: bool = False) -> "MotionLayer":
        """The layer in ``folder`` (``twin``: its vision-only twin, which must read no glove)."""
        folder = Path(folder)
        config, weights = (VISION_CONFIG, VISION_FILE) if twin else (MOTION_CONFIG, MOTION_FILE)
        path = folder / config
        try:
            doc = json.loads(path.read_text())
            # a layer written before the spread head (or the long camera map) has none
            legacy = {"spread": False, "confidence_gate": 0.0, "camera_context": 0, "camera_measure_rows": 0,
                      "camera_repair": 0.0, "fill_unseen": "frame_k"}
            layer = cls(MotionConfig.from_dict({**legacy, **doc["config"]}), int(doc["num_features"]))
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"{path}: unreadable motion layer config ({exc})") from exc
        if twin and layer.cfg.touch:
            raise ValueError(f"{path}: the vision-only twin reads the glove (config touch true)")
        state = read_safetensors(folder / weights)
        try:
            layer.load_state_dict(state)
        except RuntimeError as exc:
            raise ValueError(f"{folder / weights}: does not match {path} ({exc})") from exc
        return layer.eval().requires_grad_(False)


def has_motion(folder: str | Path) -> bool:
    return (Path(folder) / MOTION_FILE).is_file() and (Path(folder) / MOTION_CONFIG).is_file()


def has_vision_twin(folder: str | Path) -> bool:
    return (Path(folder) / VISION_FILE).is_file() and (Path(folder) / VISION_CONFIG).is_file()

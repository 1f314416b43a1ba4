"""Clip sample (training) or observed window (inference) -> the transformer's input tensors.

One builder serves both, so training and deployment cannot drift apart. Per clip, with K the
last observed pixel frame (a multiple of 4) and m = K / 4 the last observed latent frame:

* frames resized to the model resolution (full 384 x 512, tiny 96 x 128) and mapped to [-1, 1];
* ``latents``: the codec encoding of the whole clip (training only: the flow-matching x0);
* the Wan2.2-Fun-5B-InP inpaint layout -- ``mask`` (4 channels): the pixel mask (1 = frame to
  generate) with frame 0 repeated 4 times (49 -> 52 frames), viewed as (13, 4) -> 4 channels x
  13 latent frames, inverted so 1 = known, broadcast to the latent grid; ``reference``: the
  codec encoding of the clip with every unknown frame zeroed (grey in [-1, 1]);
  with ``anchored=True`` (x0_anchored models) every unknown frame is frame K instead, so the
  reference is also the anchor of the prediction: "hold frame K" in latent form; with a motion
  anchor (``ModelConfig.anchor = 'motion'``, ``dtwm_model.inference.anchoring``) the unknown frames are
  the motion layer's composite instead. ``reference_latents`` is the one place that builds it;
* ``skeleton``: the hand skeletons rendered at the model resolution from the joints, black after
  frame K, encoded with the codec;
* ``tactile`` (``TactileInputs``): per hand the standardised channels (``ChannelStats``) of every
  pixel frame (zero after K), hand centroids recovered from the render and reduced to latent
  frames by a validity-weighted mean, validity zero after m;
* training also gets ``loss_centroids`` / ``loss_valid``: the ground-truth hand locations of
  *every* latent frame (from the full render), used only to weight the loss.

``ModelInputs.model_input(noisy)`` assembles the (B, 3z + 4, T, h, w) tensor of the channel
order documented in ``dtwm_model.network.dtwm``; the observed latents are always written clean.

Encoding is the expensive part, so ``ClipEncoder`` caches, per clip, everything that does not
depend on K (video latents, full-skeleton latents, readings, centroids). With a *groupwise*
codec (latent j depends only on its own frames: the PCA codec) the per-K reference and skeleton
latents are then assembled from the cache without running the codec at all; with the causal Wan
VAE they are re-encoded per sample (its latents after m depend on the frames before them).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np
import torch

from dtwm_data import keys
from dtwm_data.channels import ChannelStats, onhand_mask
from dtwm_data.skeleton import Pinhole, hand_centroids, latent_reduce, render_skeletons
from dtwm_data.video_io import resize_frames

from .codec import VideoCodec, latent_frames
from .tactile import TactileInputs, TactilePathway

__all__ = ["ModelInputs", "InputBuilder", "ClipEncoder", "inpaint_mask", "frames_to_tensor", "to_uint8",
           "prompt_for_task"]


# ------------------------------------------------------------------------------ helpers
def frames_to_tensor(frames: np.ndarray, hw: tuple[int, int]) -> torch.Tensor:
    """(F, H0, W0, 3) uint8 RGB -> (3, F, H, W) float32 in [-1, 1], resized to ``hw``."""
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3:
        raise ValueError(f"frames must be (F, H, W, 3) RGB, got {frames.shape}")
    frames = resize_frames(frames, hw, "model")
    x = torch.from_numpy(np.ascontiguousarray(frames)).float().div_(127.5).sub_(1.0)
    return x.permute(3, 0, 1, 2).contiguous()  # (F, H, W, 3) -> (3, F, H, W)


def resize_video(video: torch.Tensor, hw: tuple[int, int]) -> torch.Tensor:
    """(C, F, H0, W0) float -> (C, F, H, W), bilinear with half-pixel centres (torch's
    ``interpolate(..., align_corners=False)``) at any size. On CPU one OpenCV resize per plane:
    4x faster than ``interpolate`` on one thread at 96x128 -> 144x192, equal to it within 1e-4."""
    if tuple(video.shape[-2:]) == tuple(hw):
        return video
    if video.device.type != "cpu" or video.dtype != torch.float32:
        return torch.nn.functional.interpolate(video.permute(1, 0, 2, 3), size=tuple(hw), mode="bilinear",
                                               align_corners=False).permute(1, 0, 2, 3)
    c, f, h0, w0 = video.shape
    planes = video.contiguous().numpy().reshape(c * f, h0, w0)
    out = np.empty((c * f, *hw), planes.dtype)  # resized into place: no list of planes to stack
    for src, dst in zip(planes, out):
        cv2.resize(src, (hw[1], hw[0]), dst=dst, interpolation=cv2.INTER_LINEAR)
    return torch.from_numpy(out).reshape(c, f, *hw)


def inpaint_mask(observed_k: int, num_frames: int, latent_hw: tuple[int, int],
                 group: int = keys.TEMPORAL_GROUP) -> torch.Tensor:
    """Wan2.2-Fun-InP observation mask (4, T, h, w): 1 = known pixel frame, 0 = to generate."""
    generate = (torch.arange(num_frames) > observed_k).float()  # pixel mask, 1 = generate
    padded = torch.cat([generate[:1].repeat(group), generate[1:]])  # frame 0 x 4: 49 -> 52
    folded = padded.view(-1, group).T  # (52,) -> (13, 4) -> (4, 13)
    known = 1.0 - folded
    return known[:, :, None, None].expand(-1, -1, *latent_hw).contiguous()


def prompt_for_task(task: str) -> str:
    """A task name -> the fixed instruction template; an instruction passes through."""
    prefix = keys.INSTRUCTION_TEMPLATE.split("{task}")[0]
    task = (task or "").strip()
    return task if task.startswith(prefix) else keys.instruction_for_task(task)


def _check_k(k: int, num_frames: int) -> int:
    k = int(k)
    if k % keys.TEMPORAL_GROUP or not 0 < k < num_frames - 1:
        raise ValueError(f"observed K={k}: must be a positive multiple of {keys.TEMPORAL_GROUP} "
                         f"below {num_frames - 1}")
    return k


# ------------------------------------------------------------------------------- inputs
@dataclass
class ModelInputs:
    """A batch of conditioning (and, for training, targets) on the latent grid.

    Latent tensors are (B, C, T, h, w); ``observed_k`` (B,) long pixel frame K per sample.
    """

    mask: torch.Tensor
    reference: torch.Tensor
    skeleton: torch.Tensor
    tactile: TactileInputs
    observed_k: torch.Tensor
    prompts: list[str]
    latents: torch.Tensor | None = None
    """Ground-truth latents of the whole clip (training)."""
    loss_centroids: torch.Tensor | None = None
    """(B, T, 2, 2) ground-truth (y, x) per latent frame and hand (training loss weight only)."""
    loss_valid: torch.Tensor | None = None
    """(B, T, 2) bool validity of ``loss_centroids``."""

    @property
    def batch_size(self) -> int:
        return int(self.mask.shape[0])

    def observed_mask(self) -> torch.Tensor:
        """(B, 1, T, 1, 1) bool, True on latent frames 0..m."""
        t = torch.arange(self.reference.shape[2], device=self.reference.device)
        m = (self.observed_k.to(t.device) // keys.TEMPORAL_GROUP).view(-1, 1)
        return (t[None] <= m)[:, None, :, None, None]

    def model_input(self, noisy: torch.Tensor) -> torch.Tensor:
        """(B, 3z + 4, T, h, w): noisy latents with the observed frames clean, mask, reference,
        skeleton (the order of ``dtwm_model.network.dtwm``)."""
        x = torch.where(self.observed_mask(), self.reference.to(noisy.dtype), noisy)
        return torch.cat([x, self.mask.to(x.dtype), self.reference.to(x.dtype),
                          self.skeleton.to(x.dtype)], dim=1)

    def to(self, device=None, dtype=None) -> "ModelInputs":
        def mv(t):
            return None if t is None else t.to(device=device, dtype=dtype if t.is_floating_point() else None)

        return replace(
            self, mask=mv(self.mask), reference=mv(self.reference), skeleton=mv(self.skeleton),
            tactile=self.tactile.to(device=device, dtype=dtype), observed_k=self.observed_k.to(device),
            latents=mv(self.latents), loss_centroids=mv(self.loss_centroids),
            loss_valid=None if self.loss_valid is None else self.loss_valid.to(device),
        )

    @staticmethod
    def cat(items: list["ModelInputs"]) -> "ModelInputs":
        """Concatenate along the batch."""
        def c(name):
            vals = [getattr(it, name) for it in items]
            return None if any(v is None for v in vals) else torch.cat(vals)

        return ModelInputs(
            mask=c("mask"), reference=c("reference"), skeleton=c("skeleton"),
            tactile=TactileInputs.cat([it.tactile for it in items]), observed_k=c("observed_k"),
            prompts=[p for it in items for p in it.prompts], latents=c("latents"),
            loss_centroids=c("loss_centroids"), loss_valid=c("loss_valid"),
        )


# ----------------------------------------------------------------------- clip encodings
@dataclass
class ClipEncoding:
    """Everything of one clip that does not depend on K (what ``ClipEncoder`` caches)."""

    latents: torch.Tensor  # (z, T, h, w) codec encoding of the clip
    skeleton: torch.Tensor | None  # (z, T, h, w) encoding of the full render (groupwise codecs)
    readings: tuple[torch.Tensor, torch.Tensor]  # per hand (F, N_h) standardised
    centroids: torch.Tensor  # (T, 2, 2) latent-reduced render centroids, all frames
    valid: torch.Tensor  # (T, 2) bool
    prompt: str
    frames: np.ndarray | None = None  # (F, H, W, 3) uint8 model-resolution frames (non-composable)
    render: np.ndarray | None = None  # (F, H, W, 3) uint8 full render (non-composable)
    pressure: np.ndarray | None = None  # (F, 2, 21, 21) float32 after edit_pressure
    holds: torch.Tensor | None = None  # (n, z, h, w): frame 4j held for a whole group (anchored)
    anchor_ks: torch.Tensor | None = None  # (n,) long: the K of each motion anchor below
    anchor_latents: torch.Tensor | None = None  # (n, z, T, h, w) reference on the motion composite
    anchor_hands: torch.Tensor | None = None  # (n, 2, HAND_CODE_SIZE) the hands' forecast code


class InputBuilder:
    """Builds ``ModelInputs`` from ClipSamples (training) and ObservedWindows (inference)."""

    def __init__(self, codec: VideoCodec, stats: ChannelStats, hw: tuple[int, int],
                 camera: Pinhole | None = None, pathway=None, num_frames: int = keys.CLIP_FRAMES,
                 anchored: bool = False, motion_layer=None, anchor_ks: tuple[int, ...] = (),
                 anchor_fn=None):
        self.codec, self.stats, self.hw = codec, stats, (int(hw[0]), int(hw[1]))
        self.anchored = bool(anchored)
        self.motion_layer = motion_layer
        """Training with a motion anchor: the motion layer (``dtwm_model.inference.motion.MotionLayer``)
        whose composite ``encode_clip`` encodes per K in ``anchor_ks``; None: frame K held."""
        self.anchor_ks = tuple(int(k) for k in anchor_ks)
        self.anchor_fn = anchor_fn
        """``(layer, window, k, hw, n) -> (MotionAnchor, forecast)``: the motion anchor of a window
        (``dtwm_model.inference.anchoring.motion_anchor``), passed in by the caller (training's
        build, the predictor) because the network layer must not import inference."""
        if motion_layer is not None and not (self.anchored and self.anchor_ks and anchor_fn is not None):
            raise ValueError("a motion anchor needs anchored=True, the K choices (anchor_ks) and "
                             "the anchor function (anchor_fn)")
        self.camera = camera or Pinhole.wilor_default()
        self.pathway = pathway  # TactilePathway: data-side hooks (edit_pressure / edit_skeleton_video)
        self.num_frames = num_frames
        self.num_latents = latent_frames(num_frames, codec.temporal_factor)
        _, _, h, w = codec.latent_shape(num_frames, *self.hw)
        self.latent_hw = (h, w)
        self._blank: dict[str, torch.Tensor] = {}
        # Per-K latents can be assembled from one full-clip encoding only when the codec is
        # groupwise and no pathway redraws the skeleton video per K (TouchWorld-style panels).
        edits = pathway is not None and \
            type(pathway).edit_skeleton_video is not TactilePathway.edit_skeleton_video
        self.composable = bool(codec.groupwise) and not edits

    # -------------------------------------------------------------------------- pieces
    def _edit_pressure(self, pressure: np.ndarray, onhand: np.ndarray) -> np.ndarray:
        return pressure if self.pathway is None else self.pathway.edit_pressure(pressure, onhand)

    def _edit_skeleton(self, video: np.ndarray, pressure: np.ndarray, k: int) -> np.ndarray:
        return video if self.pathway is None else self.pathway.edit_skeleton_video(video, pressure, k)

    def readings(self, pressure: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        """(F, 2, 21, 21) grids (NaN off-hand allowed) -> per hand (F, N_h) standardised,
        zero-padded to the clip's pixel frames."""
        std = self.stats.standardize_pressure(np.nan_to_num(np.asarray(pressure, dtype=np.float32)))
        out = []
        for hand in keys.HANDS:
            r = torch.from_numpy(std[hand])  # (F, N)
            pad = self.num_frames - r.shape[0]
            out.append(torch.cat([r, r.new_zeros(pad, r.shape[1])]) if pad > 0 else r)
        return tuple(out)

    def render(self, joints: np.ndarray, valid: np.ndarray) -> np.ndarray:
        """(F, 2, 21, 3) joints -> (F, H, W, 3) uint8 skeleton render at model resolution."""
        return render_skeletons(joints, valid, self.camera, self.hw)

    def centroids(self, render: np.ndarray, total_latents: int | None = None
                  ) -> tuple[torch.Tensor, torch.Tensor]:
        """Render -> latent-reduced centroids (T, 2, 2) and validity (T, 2), zero-padded."""
        cen, ok = hand_centroids(render)
        red, red_ok = latent_reduce(cen, ok.astype(np.float32))
        t = total_latents or self.num_latents
        c = torch.zeros(t, 2, 2)
        v = torch.zeros(t, 2, dtype=torch.bool)
        c[: red.shape[0]], v[: red.shape[0]] = torch.from_numpy(red).float(), torch.from_numpy(red_ok)
        return c, v

    def blank_latents(self, kind: str) -> torch.Tensor:
        """(z, 1, h, w) latent of one later group of constant frames: 'grey' (0) or 'black' (-1)."""
        if kind not in self._blank:
            fill = 0.0 if kind == "grey" else -1.0
            video = torch.full((3, 1 + self.codec.temporal_factor, *self.hw), fill)
            self._blank[kind] = self._encode(video)[:, 1:2]
        return self._blank[kind]

    def _encode(self, video: torch.Tensor) -> torch.Tensor:
        dev = next(iter(self.codec.buffers()), torch.empty(0)).device
        return self.codec.encode(video[None].to(dev))[0].cpu()

    def _compose(self, full: torch.Tensor, m: int, kind: str, fill: torch.Tensor | None = None
                 ) -> torch.Tensor:
        """Groupwise codecs: latents 0..m of ``full``, then ``fill`` (z, h, w) or blank groups."""
        after = self.blank_latents(kind) if fill is None else fill[:, None]
        return torch.cat([full[:, : m + 1], after.expand(-1, full.shape[1] - m - 1, -1, -1)], dim=1)

    def hold_latents(self, video: torch.Tensor) -> torch.Tensor:
        """(3, F, H, W) -> (n, z, h, w): latent of a group holding frame 4j, j = 0..n-1 (the
        possible K), so per-K anchors compose without running the codec (groupwise codecs)."""
        g = self.codec.temporal_factor
        starts = video[:, ::g]  # (3, n, H, W)
        held = starts.permute(1, 0, 2, 3)[:, :, None].expand(-1, -1, 1 + g, -1, -1)  # (n,3,1+g,H,W)
        dev = next(iter(self.codec.buffers()), torch.empty(0)).device
        return self.codec.encode(held.to(dev))[:, :, 1].cpu()

    def reference_latents(self, video: torch.Tensor, k: int, anchor=None) -> torch.Tensor:
        """The reference (z, T, h, w): frames 0..K of ``video`` (3, >= K+1, H, W; later ones are
        not read) followed by the ``anchor``'s composite (``dtwm_model.inference.anchoring.MotionAnchor``),
        else frame K repeated (anchored) or grey. Training and prediction both build it here."""
        seen = video[:, : k + 1]
        n = self.num_frames - k - 1
        if anchor is not None:
            after = anchor.frames[:, :n].to(seen)
            if after.shape[1] != n or tuple(after.shape[-2:]) != self.hw:
                raise ValueError(f"motion anchor frames {tuple(anchor.frames.shape)}: need (3, {n}, "
                                 f"{self.hw[0]}, {self.hw[1]}) after K={k}")
        elif self.anchored:
            after = seen[:, -1:].expand(-1, n, -1, -1)
        else:
            after = seen.new_zeros(3, n, *seen.shape[-2:])
        return self._encode(torch.cat([seen, after], dim=1))

    def motion_anchors(self, sample, video: torch.Tensor) -> dict:
        """ClipEncoding fields of the motion anchors of a clip (one per K in ``anchor_ks``), from
        its first K + 1 frames exactly as a node's window would carry them; {} without a layer."""
        if self.motion_layer is None:
            return {}
        from dtwm_data.clip_window import window_from_clip

        refs, hands = [], []
        for k in self.anchor_ks:
            anchor, _ = self.anchor_fn(self.motion_layer, window_from_clip(sample, k), k, self.hw,
                                       self.num_frames - k - 1)
            refs.append(self.reference_latents(video, k, anchor))
            hands.append(anchor.hands)
        return {"anchor_ks": torch.tensor(self.anchor_ks), "anchor_latents": torch.stack(refs),
                "anchor_hands": torch.stack(hands)}

    def _motion_reference(self, enc: ClipEncoding, k: int) -> tuple[torch.Tensor, torch.Tensor]:
        if enc.anchor_ks is None or k not in enc.anchor_ks.tolist():
            have = [] if enc.anchor_ks is None else enc.anchor_ks.tolist()
            raise ValueError(f"clip encoding has no motion anchor for K={k} (has {have}): re-encode "
                             f"the clip with the motion layer and these K choices (a stale cache)")
        i = enc.anchor_ks.tolist().index(k)
        return enc.anchor_latents[i], enc.anchor_hands[i]

    # -------------------------------------------------------------------------- training
    def encode_clip(self, sample) -> ClipEncoding:
        """The K-independent part of a ClipSample (see ``ClipEncoding``)."""
        if sample.video is None:
            raise ValueError(f"clip {sample.clip_id}: loaded without video")
        if sample.video.shape[0] != self.num_frames:
            raise ValueError(f"clip {sample.clip_id}: {sample.video.shape[0]} frames, expected {self.num_frames}")
        video = frames_to_tensor(sample.video, self.hw)
        render = self.render(sample.joints, sample.joints_valid)
        pressure = self._edit_pressure(np.asarray(sample.pressure, dtype=np.float32), sample.onhand)
        cen, ok = self.centroids(render)
        keep = not self.composable  # per-K re-encoding needs the pixels
        return ClipEncoding(
            latents=self._encode(video),
            skeleton=self._encode(frames_to_tensor(render, self.hw)) if self.composable else None,
            readings=self.readings(pressure), centroids=cen, valid=ok,
            prompt=sample.instruction or keys.instruction_for_task(sample.task),
            frames=to_uint8(video) if keep else None, render=render if keep else None,
            pressure=pressure if keep else None,
            holds=self.hold_latents(video) if self.anchored and self.composable else None,
            **self.motion_anchors(sample, video),
        )

    def composed_reference(self, enc: ClipEncoding, m: int) -> torch.Tensor:
        """(z, T, h, w) reference of a composable encoding observed up to latent m: latents
        0..m, then grey (or frame 4m held, anchored). The one place a reference is built from a
        cached encoding, for clips and sliding windows alike (``dtwm_model.training.latent_windows``
        yields ClipEncodings), so a change of anchor applies to both."""
        if self.anchored and enc.holds is None:
            raise ValueError("anchored inputs need ClipEncoding.holds: re-encode the clip "
                             "(a cache written by a builder without anchored=True)")
        return self._compose(enc.latents, m, "grey", enc.holds[m] if self.anchored else None)

    def training_inputs(self, enc: ClipEncoding, k: int) -> ModelInputs:
        """One clip's training inputs at observed frame K (batch of 1)."""
        k = _check_k(k, self.num_frames)
        m = k // keys.TEMPORAL_GROUP
        motion = None
        if self.motion_layer is not None:
            reference, motion = self._motion_reference(enc, k)
        if self.composable:
            if motion is None:
                reference = self.composed_reference(enc, m)
            skeleton = self._compose(enc.skeleton, m, "black")
        else:
            if motion is None:
                reference = self.reference_latents(frames_to_tensor(enc.frames, self.hw), k)
            render = enc.render.copy()
            render[k + 1:] = 0  # black after K
            skeleton = self._encode(frames_to_tensor(self._edit_skeleton(render, enc.pressure, k), self.hw))
        readings = tuple(_zero_after(r, k) for r in enc.readings)
        valid = enc.valid.clone()
        valid[m + 1:] = False
        tactile = TactileInputs(readings=tuple(r[None] for r in readings),
                                centroids=(enc.centroids * valid[..., None])[None], valid=valid[None],
                                motion=None if motion is None else motion[None])
        return ModelInputs(
            mask=inpaint_mask(k, self.num_frames, self.latent_hw)[None], reference=reference[None],
            skeleton=skeleton[None], tactile=tactile, observed_k=torch.tensor([k]),
            prompts=[enc.prompt], latents=enc.latents[None], loss_centroids=enc.centroids[None],
            loss_valid=enc.valid[None],
        )

    # ------------------------------------------------------------------------- inference
    def window_inputs(self, window, observed_k: int = keys.OBSERVED_K, anchor=None) -> ModelInputs:
        """An ObservedWindow (frames 0..K) -> inputs predicting the rest of the clip; ``anchor``
        (``dtwm_model.inference.anchoring.MotionAnchor``): the motion composite the reference encodes."""
        k = _check_k(observed_k, self.num_frames)
        frames = np.asarray(window.frames)
        if frames.shape[0] != k + 1:
            raise ValueError(f"ObservedWindow.frames: {frames.shape[0]} frames, expected K + 1 = {k + 1}")
        m = k // keys.TEMPORAL_GROUP
        video = frames_to_tensor(frames, self.hw)  # (3, K+1, H, W)
        reference = self.reference_latents(video, k, anchor)
        render = np.zeros((self.num_frames, *self.hw, 3), dtype=np.uint8)
        render[: k + 1] = self.render(window.joints, window.joints_valid)
        pressure = np.asarray(window.pressure, dtype=np.float32)
        pressure = self._edit_pressure(pressure, onhand_mask())
        cen, ok = self.centroids(render[: k + 1])  # from the plain render, as in training
        ok[m + 1:] = False
        skeleton = self._encode(frames_to_tensor(self._edit_skeleton(render, pressure, k), self.hw))
        tactile = TactileInputs(readings=tuple(r[None] for r in self.readings(pressure)),
                                centroids=cen[None], valid=ok[None],
                                motion=None if anchor is None else anchor.hands[None])
        prompt = prompt_for_task(getattr(window, "task", ""))
        return ModelInputs(mask=inpaint_mask(k, self.num_frames, self.latent_hw)[None],
                           reference=reference[None], skeleton=skeleton[None], tactile=tactile,
                           observed_k=torch.tensor([k]), prompts=[prompt])


def to_uint8(video: torch.Tensor) -> np.ndarray:
    """(3, F, H, W) in [-1, 1] -> (F, H, W, 3) uint8."""
    # the arithmetic on the contiguous layout, one permuting copy at the end (the same bytes)
    x = video.add(1.0).mul_(127.5).round_().clamp_(0, 255).to(torch.uint8)
    return x.permute(1, 2, 3, 0).contiguous().numpy()


def _zero_after(r: torch.Tensor, k: int) -> torch.Tensor:
    out = r.clone()
    out[k + 1:] = 0
    return out


# --------------------------------------------------------------------------- the cache
log = logging.getLogger(__name__)
_ENCODING_FORMAT = "dtwm_clip_encoding"


def save_encoding(enc: ClipEncoding, path: Path) -> None:
    """One ClipEncoding as safetensors (tensors and arrays; the prompt in the metadata), written
    atomically. Safetensors, not ``torch.save``: reading it back can never execute code."""
    from safetensors.torch import save_file

    tensors, arrays = {}, []
    for name, value in enc.__dict__.items():
        if name == "readings":
            tensors.update({f"readings.{h}": r for h, r in enumerate(value)})
        elif isinstance(value, np.ndarray):
            tensors[name] = torch.from_numpy(np.ascontiguousarray(value))
            arrays.append(name)
        elif isinstance(value, torch.Tensor):
            tensors[name] = value
    meta = {"format": _ENCODING_FORMAT, "prompt": enc.prompt, "numpy": ",".join(arrays)}
    tmp = path.with_name(path.name + ".tmp")
    save_file({k: v.detach().cpu().contiguous() for k, v in tensors.items()}, str(tmp), metadata=meta)
    tmp.replace(path)


def load_encoding(path: Path) -> ClipEncoding:
    """The inverse of :func:`save_encoding`; errors name the file."""
    from safetensors import SafetensorError, safe_open

    try:
        with safe_open(str(path), framework="pt") as f:
            meta = f.metadata() or {}
            tensors = {k: f.get_tensor(k) for k in f.keys()}
    except (SafetensorError, OSError) as exc:
        raise ValueError(f"{path}: unreadable clip encoding ({exc})") from exc
    if meta.get("format") != _ENCODING_FORMAT:
        raise ValueError(f"{path}: metadata 'format' must be {_ENCODING_FORMAT!r}")
    arrays = set(filter(None, meta.get("numpy", "").split(",")))
    readings = tuple(tensors.pop(f"readings.{h}") for h in range(2))
    fields = {k: v.numpy() if k in arrays else v for k, v in tensors.items()}
    return ClipEncoding(readings=readings, prompt=meta.get("prompt", ""),
                        **{"skeleton": None, **fields})


class ClipEncoder:
    """Per-clip ``ClipEncoding`` cache, optionally persisted under ``cache_dir``
    (``<clip id with / -> __>.safetensors``, :func:`save_encoding`). The codec is frozen, so
    each clip is encoded once.

    Kept in memory only for composable builders (PCA codec: a few hundred KB per clip); the Wan
    path's encodings carry the clip's pixels (tens of MB) and live on disk only."""

    def __init__(self, builder: InputBuilder, cache_dir: str | Path | None = None, enabled: bool = True):
        self.builder, self.enabled = builder, enabled
        self.cache_dir = Path(cache_dir) if cache_dir else None
        self._memory: dict[str, ClipEncoding] = {}
        self.misses = 0

    def _path(self, clip_id: str) -> Path | None:
        if self.cache_dir is None:
            return None
        return self.cache_dir / (clip_id.replace("/", "__") + ".safetensors")

    def get(self, clip_id: str, load_sample) -> ClipEncoding:
        """The clip's encoding; ``load_sample()`` (-> ClipSample) runs only on a miss."""
        if clip_id in self._memory:
            return self._memory[clip_id]
        path = self._path(clip_id)
        enc = None
        if self.enabled and path is not None and path.is_file():
            try:
                enc = load_encoding(path)
            except ValueError as exc:  # corrupt or foreign: encode again, overwrite it
                log.warning("%s; encoding the clip again", exc)
        if enc is None:
            self.misses += 1
            enc = self.builder.encode_clip(load_sample())
            if self.enabled and path is not None:
                path.parent.mkdir(parents=True, exist_ok=True)
                save_encoding(enc, path)
        if self.enabled and self.builder.composable:
            self._memory[clip_id] = enc
        return enc

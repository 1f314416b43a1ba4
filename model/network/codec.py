"""Video codecs behind one interface: the Wan2.2 VAE and a tiny PCA block codec.

Both map a clip of F = 1 + 4k pixel frames in [-1, 1] to T = 1 + k latent frames with the
causal grouping the paper relies on (appendix "Further details"): latent 0 holds pixel frame 0,
latent j > 0 holds pixel frames 4j-3 .. 4j. The transformer, the inputs builder and the sampler
only see ``VideoCodec``.

``PCABlockCodec`` exists because the Wan VAE at a size that runs on two CPU cores is both slow
and untrained: it is a linear, exactly invertible-on-its-subspace codec whose basis is fitted
(PCA) on training video, so the tiny model sees latents with real structure. Each latent cell
is one spatial block x one temporal group; no latent depends on another group's pixels, which
also makes it *groupwise* (``groupwise = True``), letting training compose per-K encodings
from a single full-clip encoding.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Iterable

import torch
from torch import nn

from .pipeline_config import WAN_VAE_FILE, CodecConfig

__all__ = [
    "VideoCodec",
    "WanVAECodec",
    "PCABlockCodec",
    "build_codec",
    "convert_wan22_vae_state_dict",
    "latent_frames",
]


def latent_frames(num_frames: int, temporal_factor: int = 4) -> int:
    """Latent frames of a causal 1 + 4k clip; raises for other lengths."""
    if num_frames < 1 or (num_frames - 1) % temporal_factor:
        raise ValueError(f"clip of {num_frames} frames: codecs need 1 + {temporal_factor}k frames")
    return 1 + (num_frames - 1) // temporal_factor


def _dtype(name: str) -> torch.dtype:
    return getattr(torch, name)


class VideoCodec(nn.Module):
    """Interface: ``encode`` (B,3,F,H,W) in [-1,1] -> normalised latents (B,z,T,h,w);
    ``decode`` the inverse. Frozen: no gradients flow through a codec in DTWM."""

    z_dim: int
    spatial_factor: int
    temporal_factor: int = 4
    groupwise: bool = False
    """True when latent j depends only on its own pixel group (frame-0 alone, then 4s)."""

    def encode(self, video: torch.Tensor) -> torch.Tensor:  # pragma: no cover - interface
        raise NotImplementedError

    def decode(self, latents: torch.Tensor) -> torch.Tensor:  # pragma: no cover - interface
        raise NotImplementedError

    def latent_shape(self, num_frames: int, height: int, width: int) -> tuple[int, int, int, int]:
        """(z, T, h, w) for a clip of the given pixel size."""
        f = self.spatial_factor
        if height % f or width % f:
            raise ValueError(f"{height}x{width} frames: codec needs multiples of {f}")
        return self.z_dim, latent_frames(num_frames, self.temporal_factor), height // f, width // f

    def _check_video(self, video: torch.Tensor) -> None:
        if video.ndim != 5 or video.shape[1] != 3:
            raise ValueError(f"codec.encode expects (B, 3, F, H, W), got {tuple(video.shape)}")
        self.latent_shape(video.shape[2], video.shape[3], video.shape[4])


# ---------------------------------------------------------------------------- Wan2.2 VAE
# Original Wan2.2 (wan/modules/vae2_2.py) -> diffusers AutoencoderKLWan key names. diffusers'
# own single-file converter (loaders.single_file_utils.convert_wan_vae_to_diffusers) only knows
# the Wan2.1 layout (flat up/down sample lists); Wan2.2 nests residual blocks and resamplers
# inside Down_/Up_ResidualBlock, so the rules are written out here.
_RESIDUAL_PARTS = {
    "residual.0.gamma": "norm1.gamma",
    "residual.2.weight": "conv1.weight",
    "residual.2.bias": "conv1.bias",
    "residual.3.gamma": "norm2.gamma",
    "residual.6.weight": "conv2.weight",
    "residual.6.bias": "conv2.bias",
    "shortcut.weight": "conv_shortcut.weight",
    "shortcut.bias": "conv_shortcut.bias",
}
_FIXED_KEYS = {
    "conv1.weight": "quant_conv.weight",
    "conv1.bias": "quant_conv.bias",
    "conv2.weight": "post_quant_conv.weight",
    "conv2.bias": "post_quant_conv.bias",
    "encoder.conv1.weight": "encoder.conv_in.weight",
    "encoder.conv1.bias": "encoder.conv_in.bias",
    "decoder.conv1.weight": "decoder.conv_in.weight",
    "decoder.conv1.bias": "decoder.conv_in.bias",
    "encoder.head.0.gamma": "encoder.norm_out.gamma",
    "encoder.head.2.weight": "encoder.conv_out.weight",
    "encoder.head.2.bias": "encoder.conv_out.bias",
    "decoder.head.0.gamma": "decoder.norm_out.gamma",
    "decoder.head.2.weight": "decoder.conv_out.weight",
    "decoder.head.2.bias": "decoder.conv_out.bias",
}
_MIDDLE = re.compile(r"^(encoder|decoder)\.middle\.(\d)\.(.+)$")
_LEVEL = re.compile(r"^(encoder|decoder)\.(downsamples|upsamples)\.(\d+)\.(downsamples|upsamples)\.(\d+)\.(.+)$")


def _convert_vae_key(key: str) -> str:
    if key in _FIXED_KEYS:
        return _FIXED_KEYS[key]
    m = _MIDDLE.match(key)
    if m:
        side, idx, rest = m.group(1), int(m.group(2)), m.group(3)
        if idx == 1:  # middle = [ResidualBlock, AttentionBlock, ResidualBlock]
            return f"{side}.mid_block.attentions.0.{rest}"
        return f"{side}.mid_block.resnets.{idx // 2}.{_RESIDUAL_PARTS.get(rest, rest)}"
    m = _LEVEL.match(key)
    if m:
        side, level, inner, rest = m.group(1), m.group(3), int(m.group(5)), m.group(6)
        block = "down_blocks" if side == "encoder" else "up_blocks"
        if rest.startswith(("resample.", "time_conv.")):
            sampler = "downsampler" if side == "encoder" else "upsampler"
            return f"{side}.{block}.{level}.{sampler}.{rest}"
        return f"{side}.{block}.{level}.resnets.{inner}.{_RESIDUAL_PARTS.get(rest, rest)}"
    return key


def convert_wan22_vae_state_dict(state_dict: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Original ``Wan2.2_VAE.pth`` key names -> diffusers ``AutoencoderKLWan`` names."""
    return {_convert_vae_key(k): v for k, v in state_dict.items()}


def wan_vae_kwargs(cfg: CodecConfig) -> dict:
    """``AutoencoderKLWan`` constructor arguments of a codec config."""
    return dict(
        base_dim=cfg.base_dim,
        decoder_base_dim=cfg.decoder_base_dim,
        z_dim=cfg.z_dim,
        dim_mult=list(cfg.dim_mult),
        num_res_blocks=cfg.num_res_blocks,
        temperal_downsample=list(cfg.temperal_downsample),
        is_residual=cfg.is_residual,
        in_channels=3 * cfg.patch_size**2,
        out_channels=3 * cfg.patch_size**2,
        patch_size=cfg.patch_size,
        scale_factor_temporal=cfg.temporal_factor,
        scale_factor_spatial=cfg.spatial_factor,
        latents_mean=list(cfg.latents_mean),
        latents_std=list(cfg.latents_std),
    )


def load_wan_vae_file(path: str | Path) -> dict[str, torch.Tensor]:
    """Read an original-format VAE file (.pth state dict or .safetensors); errors name it."""
    path = Path(path)
    if path.is_dir():
        path = path / WAN_VAE_FILE
    if not path.is_file():
        raise FileNotFoundError(
            f"Wan2.2 VAE weights not found: {path}. Download {WAN_VAE_FILE} from the "
            f"Wan-AI/Wan2.2-TI2V-5B (or Wan2.2-Fun-5B-InP) release and pass its path as "
            f"codec.vae_path (or --vae PATH)."
        )
    if path.suffix == ".safetensors":
        from safetensors.torch import load_file

        return load_file(str(path))
    state = torch.load(str(path), map_location="cpu", weights_only=True)
    if isinstance(state, dict) and "state_dict" in state and isinstance(state["state_dict"], dict):
        state = state["state_dict"]
    if not isinstance(state, dict):
        raise ValueError(f"{path}: expected a state dict, got {type(state).__name__}")
    return state


class WanVAECodec(VideoCodec):
    """diffusers ``AutoencoderKLWan`` (Wan2.2 shape) with the latents_mean/std normalisation."""

    groupwise = False  # causal convolutions carry state across groups

    def __init__(self, cfg: CodecConfig, vae=None):
        super().__init__()
        from .library_imports import compiler_free_imports

        with compiler_free_imports():
            from diffusers import AutoencoderKLWan

        self.cfg = cfg
        self.vae = vae if vae is not None else AutoencoderKLWan(**wan_vae_kwargs(cfg))
        self.vae.requires_grad_(False).eval()
        self.z_dim = cfg.z_dim
        self.spatial_factor = cfg.spatial_factor
        self.temporal_factor = cfg.temporal_factor
        # (1, z, 1, 1, 1): broadcast over (B, z, T, h, w)
        self.register_buffer("latents_mean", torch.tensor(cfg.latents_mean).view(1, -1, 1, 1, 1), persistent=False)
        self.register_buffer("latents_std", torch.tensor(cfg.latents_std).view(1, -1, 1, 1, 1), persistent=False)

    @classmethod
    def from_original(cls, path: str | Path, cfg: CodecConfig) -> "WanVAECodec":
        """Load ``Wan2.2_VAE.pth`` (original key names) into the diffusers model, strictly."""
        codec = cls(cfg)
        state = convert_wan22_vae_state_dict(load_wan_vae_file(path))
        missing, unexpected = codec.vae.load_state_dict(state, strict=False)
        if missing or unexpected:
            raise ValueError(
                f"{path}: not a Wan2.2 VAE in the configured shape; missing {missing[:5]}"
                f"{'...' if len(missing) > 5 else ''}, unexpected {unexpected[:5]}"
                f"{'...' if len(unexpected) > 5 else ''}"
            )
        return codec

    @torch.no_grad()
    def encode(self, video: torch.Tensor) -> torch.Tensor:
        self._check_video(video)
        dtype = next(self.vae.parameters()).dtype
        # argmax of the posterior, as the Wan pipelines do for conditioning latents
        z = self.vae.encode(video.to(dtype)).latent_dist.mode().float()
        return (z - self.latents_mean) / self.latents_std

    @torch.no_grad()
    def decode(self, latents: torch.Tensor) -> torch.Tensor:
        dtype = next(self.vae.parameters()).dtype
        z = latents.float() * self.latents_std + self.latents_mean
        return self.vae.decode(z.to(dtype)).sample.float().clamp(-1, 1)


# --------------------------------------------------------------------------- PCA codec
class PCABlockCodec(VideoCodec):
    """Linear block codec with the Wan grouping, for the tiny CPU configuration.

    A latent cell is one ``block x block`` pixel patch of one temporal group: frame 0 alone
    (3 x b x b values), then each group of 4 frames (4 x 3 x b x b values). Each group kind
    has its own PCA basis (``fit`` on training video), mean and scale; encode projects the
    centred block onto the top ``z_dim`` components and divides by the scale, decode is the
    transpose plus the mean. All state lives in buffers so it saves with the checkpoint.

    ``whiten=True`` scales each component to unit std (the PR-era default codec). With
    ``whiten=False`` every component of a group kind shares one scale (latents of unit *mean*
    variance), so the latent MSE is proportional to the pixel MSE: whitening gave the first
    component, ~90 % of the pixel energy, 1/z of the training loss (model audit, section B).
    """

    groupwise = True

    def __init__(self, z_dim: int = 32, block: int = 8, temporal_factor: int = 4, whiten: bool = True):
        super().__init__()
        self.z_dim, self.spatial_factor, self.temporal_factor = z_dim, block, temporal_factor
        self.whiten = whiten
        d0, d = 3 * block * block, temporal_factor * 3 * block * block
        if z_dim > d0:
            raise ValueError(f"PCABlockCodec: z_dim {z_dim} exceeds the frame-0 block size {d0}")
        for name, dim in (("first", d0), ("group", d)):
            self.register_buffer(f"{name}_mean", torch.zeros(dim))
            self.register_buffer(f"{name}_basis", torch.eye(z_dim, dim))  # (z, D), rows orthonormal
            self.register_buffer(f"{name}_scale", torch.ones(z_dim))
        self.register_buffer("fitted", torch.zeros((), dtype=torch.bool))

    @classmethod
    def from_config(cls, cfg: CodecConfig) -> "PCABlockCodec":
        return cls(z_dim=cfg.z_dim, block=cfg.spatial_factor, temporal_factor=cfg.temporal_factor,
                   whiten=cfg.pca_whiten)

    # -- block layout ------------------------------------------------------------------
    def _to_blocks(self, video: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(B,3,F,H,W) -> first (B,h,w,D0) and groups (B,k,h,w,D), D ordered (t, c, y, x)."""
        b, g = self.spatial_factor, self.temporal_factor
        B, C, F, H, W = video.shape
        h, w, k = H // b, W // b, (F - 1) // g
        first = video[:, :, 0].reshape(B, C, h, b, w, b)  # (B, c, h, y, w, x)
        first = first.permute(0, 2, 4, 1, 3, 5).reshape(B, h, w, C * b * b)
        rest = video[:, :, 1:].reshape(B, C, k, g, h, b, w, b)  # (B, c, k, t, h, y, w, x)
        rest = rest.permute(0, 2, 4, 6, 3, 1, 5, 7).reshape(B, k, h, w, g * C * b * b)
        return first, rest

    def _from_blocks(self, first: torch.Tensor, rest: torch.Tensor) -> torch.Tensor:
        b, g = self.spatial_factor, self.temporal_factor
        B, h, w, _ = first.shape
        k = rest.shape[1]
        f0 = first.reshape(B, h, w, 3, b, b).permute(0, 3, 1, 4, 2, 5)  # (B, c, h, y, w, x)
        f0 = f0.reshape(B, 3, 1, h * b, w * b)
        r = rest.reshape(B, k, h, w, g, 3, b, b).permute(0, 5, 1, 4, 2, 6, 3, 7)  # (B,c,k,t,h,y,w,x)
        r = r.reshape(B, 3, k * g, h * b, w * b)
        return torch.cat([f0, r], dim=2)

    # -- fit / encode / decode -----------------------------------------------------------
    @torch.no_grad()
    def fit(self, videos: Iterable[torch.Tensor]) -> "PCABlockCodec":
        """Fit both bases on videos (3,F,H,W) or (B,3,F,H,W) in [-1,1] (streaming moments)."""
        moments = {"first": None, "group": None}
        for video in videos:
            video = video if video.ndim == 5 else video[None]
            self._check_video(video)
            first, rest = self._to_blocks(video.double())
            for name, x in (("first", first), ("group", rest)):
                x = x.reshape(-1, x.shape[-1])  # (N, D)
                if x.shape[0] == 0:
                    continue
                s = moments[name] or [0, torch.zeros(x.shape[1], dtype=torch.float64), 0.0]
                s[0] += x.shape[0]
                s[1] = s[1] + x.sum(0)
                s[2] = s[2] + x.T @ x
                moments[name] = s
        for name, s in moments.items():
            if s is None:
                raise ValueError(f"PCABlockCodec.fit: no {name} blocks (need clips of 1 + 4k >= 5 frames)")
            n, total, outer = s
            mean = total / n
            cov = outer / n - torch.outer(mean, mean)
            evals, evecs = torch.linalg.eigh(cov)  # ascending
            top = torch.argsort(evals, descending=True)[: self.z_dim]
            getattr(self, f"{name}_mean").copy_(mean.float())
            getattr(self, f"{name}_basis").copy_(evecs[:, top].T.float())
            # floor keeps near-empty components from blowing up noise in decode
            var = evals[top].clamp_min(1e-6)
            scale = var.sqrt() if self.whiten else var.mean().sqrt().expand_as(var)
            getattr(self, f"{name}_scale").copy_(scale.float())
        self.fitted.fill_(True)
        return self

    @torch.no_grad()
    def encode(self, video: torch.Tensor) -> torch.Tensor:
        self._check_video(video)
        first, rest = self._to_blocks(video.float())
        z0 = (first - self.first_mean) @ self.first_basis.T / self.first_scale  # (B,h,w,z)
        zr = (rest - self.group_mean) @ self.group_basis.T / self.group_scale  # (B,k,h,w,z)
        z = torch.cat([z0[:, None], zr], dim=1)  # (B, T, h, w, z)
        return z.permute(0, 4, 1, 2, 3).contiguous()  # (B, z, T, h, w)

    @torch.no_grad()
    def decode(self, latents: torch.Tensor) -> torch.Tensor:
        if latents.ndim != 5 or latents.shape[1] != self.z_dim:
            raise ValueError(f"PCABlockCodec.decode expects (B, {self.z_dim}, T, h, w), got {tuple(latents.shape)}")
        first, rest = self._unproject(latents.float())
        if torch.is_grad_enabled() and latents.requires_grad:
            return self._from_blocks(first + self.first_mean, rest + self.group_mean).clamp(-1, 1)
        # inference: the same sums in the projections' own memory (a clip of blocks is ~14 MB
        # at the model size, and a prediction decodes two)
        return self._from_blocks(first.add_(self.first_mean), rest.add_(self.group_mean)).clamp_(-1, 1)


    def decode_difference(self, delta: torch.Tensor) -> torch.Tensor:
        """Pixel change (B, 3, F, H, W) of a latent change ``delta`` (B, z, T, h, w), the linear
        part of ``decode`` (no mean, no clamp), differentiable: the training loss in pixels."""
        return self._from_blocks(*self._unproject(delta))

    def _unproject(self, latents: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, z, T, h, w) -> centred blocks: first (B, h, w, D0), groups (B, k, h, w, D)."""
        z = latents.permute(0, 2, 3, 4, 1)  # (B, T, h, w, z)
        return (z[:, 0] * self.first_scale) @ self.first_basis, (z[:, 1:] * self.group_scale) @ self.group_basis


def build_codec(cfg: CodecConfig, state: dict[str, torch.Tensor] | None = None) -> VideoCodec:
    """Codec of a config: Wan VAE from ``cfg.vae_path`` (random init when None) or a PCA codec,
    optionally with saved ``state`` (PCA buffers from a checkpoint)."""
    if cfg.kind == "wan":
        codec = WanVAECodec.from_original(cfg.vae_path, cfg) if cfg.vae_path else WanVAECodec(cfg)
        codec.to(_dtype(cfg.dtype))
        codec.latents_mean, codec.latents_std = codec.latents_mean.float(), codec.latents_std.float()
        return codec
    codec = PCABlockCodec.from_config(cfg)
    if state is not None:
        codec.load_state_dict(state)
    return codec

"""The tactile pathway: each hand's glove reading added at that hand's place in the token grid.

Paper section "Tactile conditioning at the hands":

* embedding  e^h_t = W_h s^h_t + frame(t) + hand(h), averaged within each autoencoder temporal
  group (latent 0 = pixel 0, latent k = pixel frames 4k-3 .. 4k), so t indexes latent frames;
* footprint  eq. (1): a validity-gated isotropic Gaussian at (yH, xW) on the H x W token grid,
  normalised to unit mass; validity is forced to zero for every latent frame after m = K / 4;
* injector   eq. (2): after each injection block l,
  u <- u + lambda * sum_h g^h_t(p) (W_l LN_l(e^h_t) + b_l), with W_l and b_l zero-initialised.

This module holds what the variants share: the interface (``TactilePathway``), the inputs and
state, the footprint, the embedding and the injector block. The variants themselves are
plug-ins, one module each, in ``dtwm_model.network.variants`` (registry, names, how to add one); the
wrapper (``dtwm_model.network.dtwm.DTWMTransformer``) never needs to know which one it runs::

    state = pathway.prepare(inputs, grid_hw, num_latents, last_observed)   # once per prediction
    hidden = pathway.inject(block_index, hidden, state, first_frame)       # after listed blocks
    extra = pathway.extra_tokens(state)                                     # appended tokens or None
    Pathway.edit_pressure(pressure, onhand) / Pathway.edit_skeleton_video(video, pressure, k)

The last two are data-side hooks (numpy, one clip, before channel extraction / skeleton
encoding) that the input builder calls; they are the identity for DTWM.

Cell convention: token cell (i, j) sits at (i + 0.5, j + 0.5) in grid units (its centre), the
hand at (yH, xW) in the same units, so y = 0 is the top edge of the image and y = 1 the bottom
(``TactileConfig.cell_offset``; 0 gives a literal reading of eq. (1), half a cell off).

Parameter count of the tactile embedding (full size, d = 3072): per-hand maps 138 d + 147 d
(no bias: the hand embedding already is a per-hand constant, a bias would duplicate it), frame
embedding 49 d, hand embedding 2 d, observed-frame embedding 2 d: (138 + 147 + 49 + 2 + 2) d =
338 d = 1,038,336 (``embedding_parameter_count``). The paper's table gives 4,349,725 = 1415 d +
2845, not a multiple of d, so it counts components its text does not describe; the injector
(47,232,000) and all other groups match it exactly. The observed-frame term lives in the shared
embedding because the paper's VT-WM figure is exactly its embedding plus its token encoder:
with the term there, every variant's count differs from the paper's by the same 3,311,389.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import torch
from torch import nn

from dtwm_data import keys

if TYPE_CHECKING:  # annotations only: the config imports the variant registry
    from .config import TactileConfig

HAND_CODE_FRAMES = keys.PREDICT_FRAMES // keys.TEMPORAL_GROUP
"""Predicted latent frames a hand's motion code describes (the 36 predicted frames in groups of 4)."""
HAND_CODE_SIZE = 3 * HAND_CODE_FRAMES
"""Numbers per hand in ``TactileInputs.motion``: (dy, dx, spread) per predicted latent frame, in
units of ``dtwm_model.inference.motion.SPREAD_UNIT`` (``dtwm_model.inference.anchoring.hand_code``).
Here, not in anchoring, because the network reads it and must not import inference."""

# --------------------------------------------------------------------------- inputs / state
@dataclass
class TactileInputs:
    """One batch of tactile conditioning, as the input builder produces it.

    ``readings``: per hand (left, right) standardised channels ``(B, F, N_h)`` with F = 49
    pixel frames and N = (138, 147); frames after K may hold anything (they are ignored).
    ``centroids``: ``(B, T, 2, 2)`` normalised (y, x) in [0, 1] of each hand per latent frame.
    ``valid``: ``(B, T, 2)`` bool (or 0/1 float) centroid validity per latent frame and hand.
    ``motion``: ``(B, 2, HAND_CODE_SIZE)`` each hand's motion-layer forecast (predicted
    displacement and spread, ``dtwm_model.inference.anchoring.hand_code``) or None (read as zeros by a
    pathway with ``TactileConfig.motion_inputs``).
    """

    readings: tuple[torch.Tensor, torch.Tensor]
    centroids: torch.Tensor
    valid: torch.Tensor
    motion: torch.Tensor | None = None

    def __post_init__(self) -> None:
        self.readings = tuple(self.readings)
        if len(self.readings) != 2:
            raise ValueError(f"TactileInputs.readings: need (left, right), got {len(self.readings)}")
        b = self.centroids.shape[0]
        for h, r in enumerate(self.readings):
            if r.ndim != 3 or r.shape[0] != b:
                raise ValueError(f"TactileInputs.readings[{h}]: expected (B={b}, F, N), got "
                                 f"{tuple(r.shape)}")
        if self.centroids.ndim != 4 or self.centroids.shape[2:] != (2, 2):
            raise ValueError(f"TactileInputs.centroids: expected (B, T, 2, 2), got "
                             f"{tuple(self.centroids.shape)}")
        if tuple(self.valid.shape) != tuple(self.centroids.shape[:3]):
            raise ValueError(f"TactileInputs.valid: expected {tuple(self.centroids.shape[:3])}, "
                             f"got {tuple(self.valid.shape)}")
        if self.motion is not None and (self.motion.ndim != 3 or self.motion.shape[:2] != (b, 2)):
            raise ValueError(f"TactileInputs.motion: expected (B={b}, 2, N), got {tuple(self.motion.shape)}")

    @property
    def batch_size(self) -> int:
        return int(self.centroids.shape[0])

    def to(self, device=None, dtype=None) -> "TactileInputs":
        """Move to ``device``; floating tensors (readings, centroids) also to ``dtype``."""
        return TactileInputs(
            readings=tuple(r.to(device=device, dtype=dtype) for r in self.readings),
            centroids=self.centroids.to(device=device, dtype=dtype),
            valid=self.valid.to(device=device),
            motion=None if self.motion is None else self.motion.to(device=device, dtype=dtype),
        )

    @staticmethod
    def cat(items: list["TactileInputs"]) -> "TactileInputs":
        """Concatenate along the batch (e.g. the two guidance branches)."""
        return TactileInputs(
            readings=tuple(torch.cat([it.readings[h] for it in items]) for h in range(2)),
            centroids=torch.cat([it.centroids for it in items]),
            valid=torch.cat([it.valid for it in items]),
            motion=_cat_motion(items),
        )


def _cat_motion(items: list["TactileInputs"]) -> torch.Tensor | None:
    """The batch's motion codes; an item without one contributes zeros (no forecast)."""
    codes = [it.motion for it in items]
    if all(c is None for c in codes):
        return None
    like = next(c for c in codes if c is not None)
    return torch.cat([like.new_zeros(it.batch_size, *like.shape[1:]) if c is None else c
                      for c, it in zip(codes, items)])


@dataclass
class TactileState:
    """What ``prepare`` computed for one batch: it depends on the inputs, the grid and m only,
    so a sampler computes it once per prediction (``DTWMTransformer.prepare_tactile``) and
    passes it to every denoising step in place of the ``TactileInputs``.

    ``embedding``: (B, T, 2, d) per latent frame and hand; ``footprint``: (B, T, 2, H*W)
    gated and normalised (zero after m); ``grid_hw``; ``extra``: variant-specific tensors;
    ``last_observed``: (B,) m it was prepared for (set by the wrapper, checked on reuse).
    """

    embedding: torch.Tensor
    footprint: torch.Tensor | None
    grid_hw: tuple[int, int]
    extra: dict[str, Any] = field(default_factory=dict)
    last_observed: torch.Tensor | None = None


@dataclass
class ExtraTokens:
    """Tokens a variant appends after the video tokens (VT-WM).

    ``tokens`` (B, n, d); ``latent_frame`` (B, n) long: the latent frame each token belongs to,
    which gives its chunk in the block-causal mask. They run at timestep 0 with no rotary phase
    and are dropped at the output.
    """

    tokens: torch.Tensor
    latent_frame: torch.Tensor


# ------------------------------------------------------------------------------ footprint
def gaussian_footprint(
    centroids: torch.Tensor,
    grid_hw: tuple[int, int],
    sigma: float,
    valid: torch.Tensor | None = None,
    normalize: bool = True,
    eps: float = 1e-6,
    cell_offset: float = 0.5,
) -> torch.Tensor:
    """Eq. (1): Gaussians on the token grid at normalised (y, x) centroids.

    centroids (..., 2) (y, x) in [0, 1]; valid (...) bool/float or None. Returns (..., H*W),
    row-major over the grid. ``normalize``: unit mass v g / (sum v g + eps) (the injector);
    otherwise unit peak v g (the loss's spatial weight uses this with sigma 2.4).
    """
    h, w = grid_hw
    # at least float32: a bf16 grid distance loses the footprint's shape
    dtype = torch.promote_types(centroids.dtype, torch.float32) \
        if centroids.is_floating_point() else torch.float32
    rows = torch.arange(h, device=centroids.device, dtype=dtype) + cell_offset
    cols = torch.arange(w, device=centroids.device, dtype=dtype) + cell_offset
    cy = centroids[..., 0:1].to(dtype) * h  # (..., 1)
    cx = centroids[..., 1:2].to(dtype) * w
    dy2 = (rows - cy) ** 2  # (..., H)
    dx2 = (cols - cx) ** 2  # (..., W)
    g = torch.exp(-(dy2.unsqueeze(-1) + dx2.unsqueeze(-2)) / (2.0 * sigma**2))  # (..., H, W)
    g = g.flatten(-2)  # (..., H*W)
    if valid is not None:
        g = g * valid.to(dtype).unsqueeze(-1)
    # Replace non-finite centroids (an undetected hand may carry NaN) by an exact zero footprint.
    g = torch.nan_to_num(g, nan=0.0, posinf=0.0, neginf=0.0)
    if normalize:
        g = g / (g.sum(-1, keepdim=True) + eps)
    return g


def observed_latent_mask(num_latents: int, last_observed: torch.Tensor) -> torch.Tensor:
    """(B, T) bool: latent frame t <= m (observed)."""
    t = torch.arange(num_latents, device=last_observed.device)
    return t.unsqueeze(0) <= last_observed.reshape(-1, 1)


# ------------------------------------------------------------------------------- modules
class TactileEmbedding(nn.Module):
    """e^h_t = W_h s^h_t + frame(t) + hand(h) + observed(t <= K), averaged to latent frames.

    The observed-frame term is what VT-WM's tokens need to tell observation from future; the
    footprint variants only ever inject observed frames, where it is a learned constant offset.
    With ``cfg.motion_inputs`` each hand's motion-layer forecast (``TactileInputs.motion``) is
    added to that hand's embedding at every frame through a zero-initialised map (issue #26:
    the pathway sees what the hand head predicts, next to the pressure that informed it).
    """

    def __init__(self, cfg: TactileConfig, dim: int):
        super().__init__()
        self.cfg = cfg
        self.hand_maps = nn.ModuleList([nn.Linear(n, dim, bias=False) for n in cfg.num_channels])
        self.frame = nn.Embedding(cfg.num_pixel_frames, dim)
        self.hand = nn.Embedding(2, dim)
        self.observed = nn.Embedding(2, dim)
        self.motion_map = None
        if cfg.motion_inputs:
            self.motion_map = nn.Linear(HAND_CODE_SIZE, dim, bias=False)
            nn.init.zeros_(self.motion_map.weight)

    def forward(self, readings: tuple[torch.Tensor, torch.Tensor], last_observed: torch.Tensor,
                zero_reading: bool = False, motion: torch.Tensor | None = None) -> torch.Tensor:
        """readings per hand (B, F, N_h); last_observed (B,) = m; motion (B, 2, N) or None.
        Returns (B, T, 2, d)."""
        f = readings[0].shape[1]
        g = self.cfg.temporal_group
        if (f - 1) % g or f > self.cfg.num_pixel_frames:
            raise ValueError(f"tactile readings have {f} frames; need 1 + {g} k <= "
                             f"{self.cfg.num_pixel_frames}")
        frames = torch.arange(f, device=readings[0].device)
        # Pixel frames after K = 4m carry no information (the future): replaced by an exact 0,
        # so even NaN there cannot leak.
        seen = frames.unsqueeze(0) <= (g * last_observed).reshape(-1, 1)  # (B, F)
        per_hand = []
        for h, (r, lin) in enumerate(zip(readings, self.hand_maps)):
            if r.shape[-1] != lin.in_features:
                raise ValueError(f"tactile readings[{h}] have {r.shape[-1]} channels, the "
                                 f"embedding expects {lin.in_features}")
            r = r.to(lin.weight.dtype)
            keep = torch.zeros_like(seen) if zero_reading else seen
            r = torch.where(keep.unsqueeze(-1), r, torch.zeros((), dtype=r.dtype, device=r.device))
            per_hand.append(lin(r) + self.hand.weight[h])  # (B, F, d)
        e = torch.stack(per_hand, dim=2) + self.frame(frames)[None, :, None]  # (B, F, 2, d)
        e = e + self.observed(seen.long()).unsqueeze(2)  # (B, F, 1, d) over both hands
        if self.motion_map is not None:
            # None: no forecast, a zero code (still through the map: every parameter gets a
            # gradient, which distributed training needs)
            code = motion if motion is not None else e.new_zeros(e.shape[0], 2, self.motion_map.in_features)
            e = e + self.motion_map(code.to(self.motion_map.weight.dtype))[:, None]  # (B, 1, 2, d)
        return group_mean(e, g)


def group_mean(x: torch.Tensor, group: int) -> torch.Tensor:
    """(B, F, ...) over pixel frames -> (B, 1 + (F-1)/group, ...) over latent frames."""
    b, f = x.shape[:2]
    first = x[:, :1]  # latent 0 = pixel 0
    rest = x[:, 1:].reshape(b, (f - 1) // group, group, *x.shape[2:]).mean(2)  # (B, T-1, ...)
    return torch.cat([first, rest], dim=1)


class InjectorBlock(nn.Module):
    """LN_l, then W_l e + b_l with W_l, b_l zero-initialised (eq. 2)."""

    def __init__(self, dim: int):
        super().__init__()
        self.norm = nn.LayerNorm(dim)
        self.proj = nn.Linear(dim, dim)
        nn.init.zeros_(self.proj.weight)
        nn.init.zeros_(self.proj.bias)

    def forward(self, e: torch.Tensor) -> torch.Tensor:
        return self.proj(self.norm(e))


# ------------------------------------------------------------------------------ interface
class TactilePathway(nn.Module):
    """Base class of every tactile mechanism. Subclasses override the hooks and are registered
    with ``dtwm_model.network.variants.register_pathway(name)``, which sets ``name``.

    ``injection_blocks``: blocks after which ``inject`` is called. ``scale``: lambda buffer
    (not persistent, so a checkpoint never overrides the configured value). ``sigma``: the
    footprint width in use (``set_sigma`` overrides; otherwise by ``self.training``).
    """

    name: ClassVar[str] = "base"

    def __init__(self, cfg: TactileConfig, dim: int):
        super().__init__()
        self.cfg = cfg
        self.dim = dim
        self.injection_blocks: tuple[int, ...] = tuple(cfg.injection_blocks)
        self.register_buffer("scale", torch.tensor(float(cfg.scale)), persistent=False)
        self._sigma_override: float | None = None

    # ----- runtime controls
    @property
    def sigma(self) -> float:
        if self._sigma_override is not None:
            return self._sigma_override
        return self.cfg.sigma_train if self.training else self.cfg.sigma_eval

    def set_sigma(self, sigma: float | None) -> None:
        """Footprint width in latent cells; None restores 1.8 (train) / 3.0 (eval)."""
        if sigma is not None and not sigma > 0:
            raise ValueError(f"tactile sigma must be positive, got {sigma}")
        self._sigma_override = None if sigma is None else float(sigma)

    def set_scale(self, value: float) -> None:
        """lambda of eq. (2); 0 disables the pathway exactly."""
        if value < 0:
            raise ValueError(f"tactile scale must be >= 0, got {value}")
        self.scale.fill_(float(value))

    # ----- model-side hooks
    def prepare(self, inputs: TactileInputs, grid_hw: tuple[int, int], num_latents: int,
                last_observed: torch.Tensor) -> TactileState | None:
        raise NotImplementedError

    def inject(self, block_index: int, hidden: torch.Tensor, state: TactileState | None,
               first_frame: int = 0) -> torch.Tensor:
        """hidden (B, S, d) holds latent frames first_frame .. first_frame + S/(H W) - 1."""
        return hidden

    def extra_tokens(self, state: TactileState | None) -> ExtraTokens | None:
        return None

    # ----- data-side hooks (numpy, one clip). Static, so a data loader can call them on the
    # class (``pathway_class(variant).edit_pressure(...)``) without building the module.
    @staticmethod
    def edit_pressure(pressure: np.ndarray, onhand: np.ndarray) -> np.ndarray:
        """pressure (F, 2, 21, 21) normalised grids (off-hand 0 or NaN) and onhand (2, 21, 21)
        bool, before channel extraction and standardisation; returns the grids the embedding
        should see."""
        return pressure

    @staticmethod
    def edit_skeleton_video(video: np.ndarray, pressure: np.ndarray,
                            observed_k: int) -> np.ndarray:
        """video (F, H, W, 3) uint8 skeleton render (RGB), pressure (F, 2, 21, 21); returns
        the video to encode (frames after K stay as given: the input builder blanks them)."""
        return video

    # ----- bookkeeping for model-info / optimiser groups
    def parameter_groups(self) -> dict[str, list[nn.Parameter]]:
        """Named groups of this pathway's parameters (e.g. tactile_embedding, injector)."""
        return {"tactile": list(self.parameters())}


def embedding_parameter_count(cfg: TactileConfig, dim: int) -> int:
    """Closed form of ``TactileEmbedding``'s size: (N_left + N_right + F + 2 + 2) * d."""
    return (sum(cfg.num_channels) + cfg.num_pixel_frames + 2 + 2) * dim

"""DTWM, the paper's pathway: per-hand embedding, Gaussian footprint at the hand, injector."""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar

import torch
from torch import nn

from ..tactile import (
    InjectorBlock,
    TactileEmbedding,
    TactilePathway,
    TactileState,
    gaussian_footprint,
    observed_latent_mask,
)
from .registry import register_pathway

if TYPE_CHECKING:  # annotations only: the config imports the variant registry
    from ..config import TactileConfig


@register_pathway("dtwm")
class FootprintPathway(TactilePathway):
    """Eq. (1) and (2): the embedding added at each hand's footprint after the listed blocks.

    ``zero_reading``: subclasses that set it feed the embedding a zero reading (the control).
    """

    zero_reading: ClassVar[bool] = False

    def __init__(self, cfg: TactileConfig, dim: int):
        super().__init__(cfg, dim)
        self.embedding = TactileEmbedding(cfg, dim)
        self.injector = nn.ModuleDict({str(b): self.make_injector(dim)
                                       for b in self.injection_blocks})

    @staticmethod
    def make_injector(dim: int) -> nn.Module:
        """One injection block's projection (FeelWorld gates it)."""
        return InjectorBlock(dim)

    def footprint(self, inputs, grid_hw: tuple[int, int], num_latents: int,
                  valid: torch.Tensor) -> torch.Tensor:
        """(B, T, 2, H*W) unit-mass footprints; ``valid`` already gated by t <= m."""
        return gaussian_footprint(inputs.centroids[:, :num_latents], grid_hw, self.sigma,
                                  valid=valid, eps=self.cfg.footprint_eps,
                                  cell_offset=self.cfg.cell_offset)

    def prepare(self, inputs, grid_hw, num_latents, last_observed):
        if inputs is None:
            return None
        if inputs.centroids.shape[1] < num_latents:
            raise ValueError(f"TactileInputs.centroids cover {inputs.centroids.shape[1]} latent "
                             f"frames, the video has {num_latents}")
        emb = self.embedding(inputs.readings, last_observed, zero_reading=self.zero_reading,
                             motion=inputs.motion)
        emb = emb[:, :num_latents]  # (B, T, 2, d)
        seen = observed_latent_mask(num_latents, last_observed)  # (B, T)
        valid = inputs.valid[:, :num_latents].bool() & seen.unsqueeze(-1)  # (B, T, 2)
        fp = self.footprint(inputs, grid_hw, num_latents, valid).to(emb.dtype)
        # Footprints after m are exactly zero (validity gated above): a run of tokens that
        # starts after the last observed frame of every sample gets nothing, so inject skips it.
        return TactileState(embedding=emb, footprint=fp, grid_hw=tuple(grid_hw),
                            extra={"last_injected": int(last_observed.max())})

    def residual(self, block_index: int, state: TactileState, first: int, count: int
                 ) -> torch.Tensor:
        """(B, count * H * W, d) residual for latent frames first .. first + count - 1."""
        e = state.embedding[:, first:first + count]  # (B, n, 2, d)
        g = state.footprint[:, first:first + count]  # (B, n, 2, HW)
        p = self.injector[str(block_index)](e)  # (B, n, 2, d)
        r = torch.einsum("bthp,bthd->btpd", g.to(p.dtype), p)  # (B, n, HW, d)
        return r.reshape(r.shape[0], -1, r.shape[-1])  # (B, n*HW, d)

    def inject(self, block_index, hidden, state, first_frame=0):
        if state is None or block_index not in self.injection_blocks:
            return hidden
        hw = state.grid_hw[0] * state.grid_hw[1]
        if hidden.shape[1] % hw:
            raise ValueError(f"inject: {hidden.shape[1]} tokens is not a whole number of "
                             f"{state.grid_hw} latent frames")
        if first_frame > state.extra.get("last_injected", first_frame):
            return hidden
        count = hidden.shape[1] // hw
        r = self.residual(block_index, state, first_frame, count)
        return hidden + (self.scale * r).to(hidden.dtype)

    def parameter_groups(self):
        return {"tactile_embedding": list(self.embedding.parameters()),
                "injector": list(self.injector.parameters())}

"""VT-WM: the tactile reading as appended tokens instead of a residual at the hands."""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
from torch import nn

from ..tactile import ExtraTokens, TactileEmbedding, TactilePathway, TactileState
from .registry import register_pathway

if TYPE_CHECKING:  # annotations only: the config imports the variant registry
    from ..config import TactileConfig


@register_pathway("vtwm")
class VTWMPathway(TactilePathway):
    """One token per latent frame and hand (2 T), appended to the video tokens.

    token = x + MLP(x), x = e (whose observed-frame term marks t <= m), MLP = LayerNorm, Linear,
    SiLU, Linear (zero output layer); readings after K are 0 (the standardised mean). Tokens
    join the chunk of their latent frame; nothing is injected per block.
    """

    def __init__(self, cfg: TactileConfig, dim: int):
        super().__init__(cfg, dim)
        self.injection_blocks = ()
        self.embedding = TactileEmbedding(cfg, dim)
        self.encoder = nn.Sequential(nn.LayerNorm(dim), nn.Linear(dim, dim), nn.SiLU(),
                                     nn.Linear(dim, dim))
        nn.init.zeros_(self.encoder[3].weight)
        nn.init.zeros_(self.encoder[3].bias)

    def prepare(self, inputs, grid_hw, num_latents, last_observed):
        if inputs is None:
            return None
        emb = self.embedding(inputs.readings, last_observed, motion=inputs.motion)[:, :num_latents]  # (B, T, 2, d)
        x = emb + self.encoder(emb)
        b, t = x.shape[:2]
        frames = torch.arange(t, device=x.device).repeat_interleave(2)  # (2T,) (t, hand) order
        return TactileState(embedding=emb, footprint=None, grid_hw=tuple(grid_hw), extra={
            "tokens": x.reshape(b, t * 2, -1),  # (B, 2T, d)
            "latent_frame": frames.unsqueeze(0).expand(b, -1)})

    def extra_tokens(self, state):
        if state is None:
            return None
        return ExtraTokens(state.extra["tokens"], state.extra["latent_frame"])

    def parameter_groups(self):
        return {"tactile_embedding": list(self.embedding.parameters()),
                "tactile_tokens": list(self.encoder.parameters())}

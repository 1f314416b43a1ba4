"""FeelWorld: one global, gated feature per hand instead of a footprint at the hand."""

from __future__ import annotations

import torch
from torch import nn

from ..tactile import InjectorBlock
from .dtwm import FootprintPathway
from .registry import register_pathway


class GatedInjectorBlock(InjectorBlock):
    """The projected feature scaled by sigmoid(w^T LN(e) + c) (d + 1 parameters more)."""

    def __init__(self, dim: int):
        super().__init__(dim)
        self.gate = nn.Linear(dim, 1)
        nn.init.zeros_(self.gate.weight)
        nn.init.zeros_(self.gate.bias)

    def forward(self, e: torch.Tensor) -> torch.Tensor:
        n = self.norm(e)
        return torch.sigmoid(self.gate(n)) * self.proj(n)


@register_pathway("feelworld")
class FeelWorldPathway(FootprintPathway):
    """A uniform footprint over the token grid (still zero for an undetected hand and after m)
    and a learned gate per injection block."""

    @staticmethod
    def make_injector(dim: int) -> nn.Module:
        return GatedInjectorBlock(dim)

    def footprint(self, inputs, grid_hw, num_latents, valid):
        v = valid.to(inputs.centroids.dtype if inputs.centroids.is_floating_point()
                     else torch.float32).unsqueeze(-1)  # (B, T, 2, 1)
        hw = grid_hw[0] * grid_hw[1]
        g = v.expand(*v.shape[:3], hw)  # (B, T, 2, HW)
        return g / (g.sum(-1, keepdim=True) + self.cfg.footprint_eps)

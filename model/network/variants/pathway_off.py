"""A DTWM checkpoint evaluated with the pathway switched off (lambda = 0)."""

from __future__ import annotations

from dataclasses import replace

from dtwm_model.network.config import TactileConfig
from .dtwm import FootprintPathway
from .registry import register_pathway


@register_pathway("pathway_off")
class PathwayOff(FootprintPathway):
    """DTWM's modules with lambda forced to 0 whatever the config says."""

    def __init__(self, cfg: TactileConfig, dim: int):
        super().__init__(replace(cfg, scale=0.0), dim)

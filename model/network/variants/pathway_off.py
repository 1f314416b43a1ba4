"""A DTWM checkpoint evaluated with the pathway switched off (lambda = 0)."""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

from .dtwm import FootprintPathway
from .registry import register_pathway

if TYPE_CHECKING:  # annotations only: the config imports the variant registry
    from ..config import TactileConfig


@register_pathway("pathway_off")
class PathwayOff(FootprintPathway):
    """DTWM's modules with lambda forced to 0 whatever the config says."""

    def __init__(self, cfg: TactileConfig, dim: int):
        super().__init__(replace(cfg, scale=0.0), dim)

"""The capacity-matched control: DTWM with the reading zeroed before the embedding."""

from __future__ import annotations

from .dtwm import FootprintPathway
from .registry import register_pathway


@register_pathway("control")
class ControlPathway(FootprintPathway):
    """The reading is zeroed before the embedding; frame and hand terms are still trained at
    the hands, so parameter counts equal DTWM's."""

    zero_reading = True

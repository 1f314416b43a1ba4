"""DTWM fed one contact bit per hand and frame instead of pressure."""

from __future__ import annotations

import numpy as np

from dtwm_data.tactile_edits import contact_bits

from .dtwm import FootprintPathway
from .registry import register_pathway


@register_pathway("contact_bit")
class ContactBitPathway(FootprintPathway):
    """DTWM's modules; the grids rewritten by ``dtwm_data.tactile_edits.contact_bits``."""

    @staticmethod
    def edit_pressure(pressure: np.ndarray, onhand: np.ndarray) -> np.ndarray:
        return contact_bits(pressure, onhand)

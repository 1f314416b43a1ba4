"""DTWM fed per-taxel contact instead of pressure (the force magnitude removed)."""

from __future__ import annotations

import numpy as np

from dtwm_data.tactile_edits import taxel_contact

from .dtwm import FootprintPathway
from .registry import register_pathway


@register_pathway("taxel_contact")
class TaxelContactPathway(FootprintPathway):
    """DTWM's modules; the grids rewritten by ``dtwm_data.tactile_edits.taxel_contact``."""

    @staticmethod
    def edit_pressure(pressure: np.ndarray, onhand: np.ndarray) -> np.ndarray:
        return taxel_contact(pressure, onhand)

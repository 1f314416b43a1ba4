"""What the ablated tactile variants feed the model instead of the glove grids (numpy only).

Appendix "Other visual-tactile world models" and "Training schedules and variants" of the paper:
the per-taxel contact and per-hand contact-bit variants rewrite the normalised pressure grids
before channel extraction; TouchWorld draws the grids as panels into the hand-skeleton video.
Each function works on one clip and returns a new array (its input is never written to). The
variants in ``dtwm_model.network.variants`` call these as their data-side hooks, so a data loader can
apply them without building a module.
"""

from __future__ import annotations

import numpy as np

from . import keys
from .channels import hand_contact, layout

CONTACT_VALUE = 1.0
"""The "constant" the ablated inputs write where there is contact (the paper leaves it open)."""


def pressure_taxel_cells(hand: str) -> np.ndarray:
    """(21, 21) bool: the hand's pressure-taxel cells (on-hand cells that are not flexion)."""
    lay = layout(hand)
    flexion = lay.onhand & lay.flexion[np.clip(lay.channel_of_cell, 0, None)]
    return lay.onhand & ~flexion


def taxel_contact(pressure: np.ndarray, onhand: np.ndarray) -> np.ndarray:
    """Per-taxel contact: each pressure taxel > ``keys.CONTACT_TAXEL_THRESHOLD`` becomes
    ``CONTACT_VALUE``, else 0; flexion cells unchanged (only the force magnitude is removed).

    pressure (F, 2, 21, 21) normalised grids (off-hand 0 or NaN), onhand (2, 21, 21) bool.
    """
    out = np.array(pressure, dtype=np.float32, copy=True)
    for h, hand in enumerate(keys.HANDS):
        taxel = pressure_taxel_cells(hand) & np.asarray(onhand[h], dtype=bool)
        grid = out[:, h]  # (F, 21, 21) view
        pressed = np.nan_to_num(grid) > keys.CONTACT_TAXEL_THRESHOLD
        grid[:, taxel] = np.where(pressed[:, taxel], CONTACT_VALUE, 0.0)
    return out


def contact_bits(pressure: np.ndarray, onhand: np.ndarray) -> np.ndarray:
    """One contact bit per hand and frame: every on-hand cell is ``CONTACT_VALUE`` when the
    hand is in contact by the data layer's definition (``channels.hand_contact``: more than 2 %
    of its deduplicated pressure taxels exceed 0.05), else 0. Shapes as ``taxel_contact``."""
    out = np.array(pressure, dtype=np.float32, copy=True)
    for h, hand in enumerate(keys.HANDS):
        bit = hand_contact(np.nan_to_num(out[:, h]), hand).in_contact  # (F,)
        cells = np.asarray(onhand[h], dtype=bool)
        out[:, h][:, cells] = np.where(bit[:, None], CONTACT_VALUE, 0.0)
    return out


def draw_tactile_panels(video: np.ndarray, pressure: np.ndarray, observed_k: int,
                        model_height: int = 384) -> np.ndarray:
    """TouchWorld's panels: each hand's 21 x 21 grid clipped to [0, 1] in grayscale at 4 px
    per cell (84 x 84, off-hand black) inside a 1 px grey frame whose outer corner is 6 px from
    the top-left (left hand) / top-right (right hand) corner, on frames 0..K. Sizes are the
    paper's at 384 rows and scale with the video height.

    video (F, H, W, 3) uint8 skeleton render, pressure (F, 2, 21, 21); frames after K are
    returned as given (the input builder blanks them).
    """
    out = np.array(video, copy=True)
    f, h, w = out.shape[:3]
    s = h / model_height
    cell, margin, border = max(1, round(4 * s)), max(0, round(6 * s)), 1
    size = 21 * cell
    for hand in range(2):
        x0 = margin + border if hand == 0 else w - margin - border - size
        y0 = margin + border
        if x0 - border < 0 or x0 + size + border > w or y0 + size + border > h:
            raise ValueError(f"skeleton video {h}x{w} too small for {size}px tactile panels")
        for t in range(min(f, observed_k + 1)):
            grid = np.clip(np.nan_to_num(pressure[t, hand].astype(np.float32)), 0.0, 1.0)
            panel = np.round(grid * 255).astype(np.uint8).repeat(cell, 0).repeat(cell, 1)
            out[t, y0 - border:y0 + size + border, x0 - border:x0 + size + border] = 128
            out[t, y0:y0 + size, x0:x0 + size] = panel[..., None]
    return out

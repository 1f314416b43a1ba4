"""The ablated variants' data-side rewrites of the glove grids (``dtwm_data.tactile_edits``)."""

from __future__ import annotations

import numpy as np

from dtwm_data import keys
from dtwm_data.channels import layout, onhand_mask, pressure_contact
from dtwm_data.tactile_edits import CONTACT_VALUE, contact_bits, draw_tactile_panels, taxel_contact


def _grids(f=9, seed=0):
    rng = np.random.default_rng(seed)
    onhand = onhand_mask()
    p = rng.uniform(0, 0.12, size=(f, 2, 21, 21)).astype(np.float32)
    return np.where(onhand[None], p, 0.0).astype(np.float32), onhand


def _flex(hand):
    lay = layout(hand)
    return lay.onhand & lay.flexion[np.clip(lay.channel_of_cell, 0, None)]


def test_taxel_contact_thresholds_pressure_keeps_flexion():
    p, onhand = _grids()
    out = taxel_contact(p, onhand)
    for h, hand in enumerate(keys.HANDS):
        flex = _flex(hand)
        taxel = onhand[h] & ~flex
        assert np.array_equal(out[:, h][:, flex], p[:, h][:, flex])
        want = np.where(p[:, h][:, taxel] > keys.CONTACT_TAXEL_THRESHOLD, CONTACT_VALUE, 0.0)
        assert np.array_equal(out[:, h][:, taxel], want)
        assert np.array_equal(out[:, h][:, ~onhand[h]], p[:, h][:, ~onhand[h]])


def test_contact_bit_is_the_data_layers_in_contact():
    p, onhand = _grids(f=12)
    p[:4] *= 0.3  # some frames out of contact
    out = contact_bits(p, onhand)
    contact = pressure_contact(p).in_contact  # (F, 2)
    assert contact.any() and not contact.all()
    for h in range(2):
        cells = out[:, h][:, onhand[h]]  # (F, 217)
        assert np.array_equal(cells, np.where(contact[:, h:h + 1], CONTACT_VALUE, 0.0)
                              .repeat(cells.shape[1], 1))


def test_touchworld_panels_at_model_resolution():
    p, _ = _grids(f=20)
    video = np.zeros((20, keys.MODEL_H, keys.MODEL_W, 3), np.uint8)
    out = draw_tactile_panels(video, p, 12)
    assert out.shape == video.shape and not out[13:].any()  # blank after K
    r, c = 7, 11
    for h, x0 in ((0, 7), (1, keys.MODEL_W - 7 - 84)):
        want = np.round(np.clip(p[5, h, r, c], 0, 1) * 255)
        assert (out[5, 7 + 4 * r:7 + 4 * r + 4, x0 + 4 * c:x0 + 4 * c + 4] == want).all()
        assert (out[5, 6, x0 - 1:x0 + 85] == 128).all()  # grey frame, 6 px from the top
        assert not out[5, :6].any()
    assert np.array_equal(draw_tactile_panels(video[:2, :192, :256], p[:2], 1)[1, 3, 3], [128] * 3)


def test_rewrites_leave_their_input_untouched():
    p, onhand = _grids()
    before = p.copy()
    taxel_contact(p, onhand), contact_bits(p, onhand)
    assert np.array_equal(p, before)

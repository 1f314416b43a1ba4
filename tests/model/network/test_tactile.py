"""Tactile pathway: embedding, footprint of eq. (1), injector of eq. (2), variants' contract."""

from __future__ import annotations

import math

import pytest
import torch

from dtwm_model.network.config import TactileConfig
from dtwm_model.network.tactile import TactileInputs, embedding_parameter_count, gaussian_footprint, group_mean
from dtwm_model.network.variants import build_tactile_pathway
from dtwm_model.network.variants.control import ControlPathway
from dtwm_model.network.variants.dtwm import FootprintPathway
from dtwm_model.network.variants.pathway_off import PathwayOff

D = 16
GRID = (6, 8)
T = 13


def _inputs(b=2, seed=0, dtype=torch.float64):
    g = torch.Generator().manual_seed(seed)
    return TactileInputs(
        readings=(torch.randn(b, 49, 138, generator=g, dtype=dtype),
                  torch.randn(b, 49, 147, generator=g, dtype=dtype)),
        centroids=torch.rand(b, T, 2, 2, generator=g, dtype=dtype),
        valid=torch.ones(b, T, 2, dtype=torch.bool))


def _randomize(module, seed=1):
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in module.parameters():
            p.copy_(torch.randn(p.shape, generator=g, dtype=p.dtype))


def _pathway(cls=FootprintPathway, **kw):
    return cls(TactileConfig(injection_blocks=(0, 2), **kw), D).double()


def test_footprint_unit_mass_at_cell_centre():
    h, w = GRID
    i, j = 2, 5
    c = torch.tensor([[(i + 0.5) / h, (j + 0.5) / w]], dtype=torch.float64)
    for sigma in (0.7, 1.8, 3.0):
        g = gaussian_footprint(c, GRID, sigma)
        assert g.shape == (1, h * w)
        assert torch.allclose(g.sum(-1), torch.ones(1, dtype=torch.float64), atol=1e-6)
        assert int(g.argmax()) == i * w + j
    peak = gaussian_footprint(c, GRID, 2.4, normalize=False).reshape(h, w)
    assert float(peak[i, j]) == 1.0
    # isotropic: equal at equal distances from the centre
    assert torch.isclose(peak[i - 1, j], peak[i + 1, j]) and torch.isclose(peak[i, j - 1],
                                                                          peak[i, j + 1])
    expected = math.exp(-1.0 / (2 * 2.4**2))
    assert math.isclose(float(peak[i + 1, j]), expected, rel_tol=1e-12)


def test_footprint_offset_zero_is_literal_eq1():
    c = torch.tensor([[0.5, 0.5]], dtype=torch.float64)
    g = gaussian_footprint(c, GRID, 1.0, normalize=False, cell_offset=0.0).reshape(GRID)
    assert float(g[3, 4]) == 1.0  # (i - yH) = 0 at i = 3, j = 4


def test_invalid_or_nan_hand_contributes_exactly_nothing():
    c = torch.tensor([[0.3, 0.4], [float("nan"), 0.2]], dtype=torch.float64)
    valid = torch.tensor([False, False])
    g = gaussian_footprint(c, GRID, 1.8, valid=valid)
    assert torch.equal(g, torch.zeros_like(g))


def test_group_mean_follows_autoencoder_grouping():
    x = torch.randn(2, 49, 3, dtype=torch.float64)
    y = group_mean(x, 4)
    assert y.shape == (2, 13, 3)
    assert torch.equal(y[:, 0], x[:, 0])
    for k in (1, 5, 12):
        assert torch.allclose(y[:, k], x[:, 4 * k - 3:4 * k + 1].mean(1))


def test_sigma_follows_mode_and_override():
    p = _pathway()
    p.train()
    assert p.sigma == 1.8
    p.eval()
    assert p.sigma == 3.0
    p.set_sigma(2.2)
    assert p.sigma == 2.2
    p.set_sigma(None)
    assert p.sigma == 3.0
    with pytest.raises(ValueError):
        p.set_sigma(0.0)


def test_zero_initialised_injector_is_exact_identity():
    p = _pathway()
    state = p.prepare(_inputs(), GRID, T, torch.tensor([3, 5]))
    hidden = torch.randn(2, T * 48, D, dtype=torch.float64)
    for block in (0, 2):
        assert torch.equal(p.inject(block, hidden, state), hidden)
    # the projection still gets gradient at init (zero weight, non-zero input)
    p.injector["0"].proj.weight.requires_grad_(True)
    hidden = hidden.requires_grad_(True)
    p.inject(0, hidden, state).square().sum().backward()
    assert p.injector["0"].proj.weight.grad.abs().sum() > 0


def test_validity_forced_zero_after_m_and_readings_after_k_ignored():
    p = _pathway()
    _randomize(p)
    m = torch.tensor([3, 5])
    a = _inputs(seed=0)
    b = _inputs(seed=0)
    for s, mi in enumerate(m.tolist()):
        for h in range(2):
            b.readings[h][s, 4 * mi + 1:] = float("nan")  # future readings
        b.centroids[s, mi + 1:] = torch.rand_like(b.centroids[s, mi + 1:])
    sa, sb = p.prepare(a, GRID, T, m), p.prepare(b, GRID, T, m)
    assert torch.equal(sa.embedding, sb.embedding) and torch.equal(sa.footprint, sb.footprint)
    for s, mi in enumerate(m.tolist()):
        assert torch.equal(sa.footprint[s, mi + 1:], torch.zeros_like(sa.footprint[s, mi + 1:]))
        assert bool((sa.footprint[s, :mi + 1].sum(-1) > 0.99).all())
    hidden = torch.randn(2, T * 48, D, dtype=torch.float64)
    out = p.inject(0, hidden, sa)
    assert not torch.equal(out, hidden)
    for s, mi in enumerate(m.tolist()):  # predicted tokens untouched
        assert torch.equal(out[s, (mi + 1) * 48:], hidden[s, (mi + 1) * 48:])


def test_inject_on_a_frame_subset_matches_full():
    p = _pathway()
    _randomize(p)
    state = p.prepare(_inputs(), GRID, T, torch.tensor([6, 6]))
    hidden = torch.randn(2, T * 48, D, dtype=torch.float64)
    full = p.inject(2, hidden, state)
    part = p.inject(2, hidden[:, 4 * 48:], state, first_frame=4)
    assert torch.allclose(part, full[:, 4 * 48:], atol=1e-12)


def test_scale_zero_disables_exactly_and_is_not_checkpointed():
    p = _pathway()
    _randomize(p)
    state = p.prepare(_inputs(), GRID, T, torch.tensor([3, 3]))
    hidden = torch.randn(2, T * 48, D, dtype=torch.float64)
    p.set_scale(0.0)
    assert torch.equal(p.inject(0, hidden, state), hidden)
    off = _pathway(PathwayOff)
    off.load_state_dict(p.state_dict())
    assert float(off.scale) == 0.0 and "scale" not in p.state_dict()
    with pytest.raises(ValueError):
        p.set_scale(-1.0)


def test_control_ignores_the_reading_but_keeps_frame_and_hand_terms():
    p = _pathway(ControlPathway)
    _randomize(p)
    m = torch.tensor([3, 3])
    a, b = _inputs(seed=0), _inputs(seed=0)
    b.readings[0].normal_()
    b.readings[1].normal_()
    sa, sb = p.prepare(a, GRID, T, m), p.prepare(b, GRID, T, m)
    assert torch.equal(sa.embedding, sb.embedding)
    hidden = torch.zeros(2, T * 48, D, dtype=torch.float64)
    assert p.inject(0, hidden, sa).abs().sum() > 0
    dtwm = _pathway()
    dtwm.load_state_dict(p.state_dict())  # same parameters, same names
    assert not torch.equal(dtwm.prepare(a, GRID, T, m).embedding,
                           dtwm.prepare(b, GRID, T, m).embedding)


def test_embedding_parameter_count_and_groups():
    cfg = TactileConfig()
    p = build_tactile_pathway(cfg, 3072)
    groups = {k: sum(x.numel() for x in v) for k, v in p.parameter_groups().items()}
    assert groups["tactile_embedding"] == embedding_parameter_count(cfg, 3072) == 1_038_336
    assert groups["injector"] == 5 * (2 * 3072 + 3072 * 3072 + 3072) == 47_232_000
    assert sum(groups.values()) == sum(x.numel() for x in p.parameters())


def test_bad_inputs_are_named():
    p = _pathway()
    bad = _inputs()
    with pytest.raises(ValueError, match="readings"):
        TactileInputs(readings=(bad.readings[0][:, :, :10], bad.readings[1][:1]),
                      centroids=bad.centroids, valid=bad.valid)
    wrong = TactileInputs(readings=(bad.readings[1], bad.readings[1]),
                          centroids=bad.centroids, valid=bad.valid)
    with pytest.raises(ValueError, match="channels"):
        p.prepare(wrong, GRID, T, torch.tensor([3, 3]))


# ------------------------------------------------------------------ issue #6 variants
# (their data-side rewrites are tested in tests/data/test_tactile_edits.py)
from dtwm_model.network.variants import variant_names  # noqa: E402
from dtwm_model.network.variants.feelworld import FeelWorldPathway  # noqa: E402
from dtwm_model.network.variants.vtwm import VTWMPathway  # noqa: E402


def test_feelworld_uniform_footprint_and_gate():
    p = _pathway(FeelWorldPathway)
    assert torch.equal(p.inject(0, torch.ones(2, T * 48, D, dtype=torch.float64),
                                p.prepare(_inputs(), GRID, T, torch.tensor([3, 3]))),
                       torch.ones(2, T * 48, D, dtype=torch.float64))  # zero init
    _randomize(p)
    inp = _inputs()
    inp.valid[0, 1, 0] = False
    st = p.prepare(inp, GRID, T, torch.tensor([3, 3]))
    fp = st.footprint
    assert torch.allclose(fp[:, :4][inp.valid[:, :4]], torch.full_like(
        fp[:, :4][inp.valid[:, :4]], 1 / 48), atol=1e-6)
    assert torch.equal(fp[0, 1, 0], torch.zeros(48, dtype=torch.float64))
    assert torch.equal(fp[:, 4:], torch.zeros_like(fp[:, 4:]))


def test_vtwm_tokens_one_per_latent_frame_and_hand():
    p = _pathway(VTWMPathway)
    assert p.injection_blocks == ()
    st = p.prepare(_inputs(), GRID, T, torch.tensor([3, 5]))
    extra = p.extra_tokens(st)
    assert extra.tokens.shape == (2, 2 * T, D)
    assert extra.latent_frame[0].tolist() == [t for t in range(T) for _ in range(2)]
    # zero-initialised encoder output: token = embedding, whose observed-frame term differs
    # between observed (t <= 3) and future latent frames
    assert torch.allclose(extra.tokens[0].reshape(T, 2, D), st.embedding[0], atol=1e-12)
    obs = p.embedding.observed.weight  # (2, d)
    assert not torch.allclose(obs[0], obs[1])


def test_variant_parameter_counts_at_full_width():
    counts = {}
    for name in variant_names():
        with torch.device("meta"):
            counts[name] = sum(x.numel() for x in build_tactile_pathway(
                TactileConfig(variant=name), 3072).parameters())
    same = {counts[n] for n in ("dtwm", "control", "touchworld", "taxel_contact",
                                "contact_bit", "pathway_off")}
    assert same == {1_038_336 + 47_232_000}
    assert counts["feelworld"] - counts["touchworld"] == 5 * 3_073  # as in the paper
    # VT-WM: embedding (observed-frame term included) + LN/linear/SiLU/linear encoder
    assert counts["vtwm"] == 1_038_336 + 2 * 3072 + 2 * (3072 * 3072 + 3072)


def test_observed_frame_term_marks_observation_only():
    """With zero readings the embedding is frame + hand + observed(t <= K): latent frames up
    to m carry observed[1], later ones observed[0]."""
    p = _pathway()
    _randomize(p)
    inp = _inputs(b=1)
    zero = TactileInputs(readings=tuple(torch.zeros_like(r) for r in inp.readings),
                         centroids=inp.centroids, valid=inp.valid)
    m = 4
    e = p.embedding(zero.readings, torch.tensor([m]))[0]  # (T, 2, d)
    emb = p.embedding
    frames = group_mean(emb.frame.weight[None, :49], 4)[0]  # (T, d)
    for t in range(T):
        want = frames[t][None] + emb.hand.weight + emb.observed.weight[int(t <= m)][None]
        assert torch.allclose(e[t], want, atol=1e-10), t


def test_inject_skips_frames_after_m_where_the_residual_is_exactly_zero():
    """A run of tokens after every sample's last observed frame gets nothing: its footprint
    is zero (validity gated at m), so the skipped residual is exactly zero."""
    p = _pathway()
    _randomize(p)
    st = p.prepare(_inputs(), GRID, T, torch.tensor([3, 2]))
    hw = GRID[0] * GRID[1]
    hidden = torch.randn(2, (T - 4) * hw, D, dtype=torch.float64)
    assert torch.equal(p.residual(0, st, 4, T - 4), torch.zeros_like(hidden))
    assert p.inject(0, hidden, st, first_frame=4) is hidden
    assert not torch.equal(p.inject(0, hidden[:, :hw], st, first_frame=3), hidden[:, :hw])

"""DTWMTransformer on the tiny preset in float64: leak tests (bit-exact), zero-init
properties, the observed K/V cache, equivalence with the diffusers forward."""

from __future__ import annotations

import copy
import dataclasses

import pytest
import torch
from diffusers import WanTransformer3DModel
from pipeline_factory import model_batch

from dtwm_model.network.config import ModelConfig
from dtwm_model.network.dtwm import DTWMTransformer
from dtwm_model.network.tactile import TactileInputs

T, H, W = 13, 8, 12  # latent grid; 4 x 6 tokens per latent frame
HW = (H // 2) * (W // 2)
# v-prediction (the paper's output): the tiny preset's x0_anchored output layer starts at zero,
# which would make every output compared here zero (test_parameterisation covers that model)
CFG = dataclasses.replace(ModelConfig.preset("tiny"), prediction="velocity")
Z = CFG.latent_channels


def _randomize(module, seed, scale=0.2):
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in module.parameters():
            p.copy_(scale * torch.randn(p.shape, generator=g, dtype=p.dtype))


@pytest.fixture(scope="module")
def base():
    torch.manual_seed(0)
    return DTWMTransformer(CFG).double().eval()


@pytest.fixture(scope="module")
def trained(base):
    """A model whose skeleton channels and tactile injector are non-zero (as after training)."""
    model = copy.deepcopy(base)
    _randomize(model.tactile, 1, scale=0.5)
    with torch.no_grad():
        model.transformer.patch_embedding.weight[:, CFG.pretrained_in_channels:].normal_(0, 0.1)
    return model


def _batch(b=2, seed=0):
    return model_batch(CFG, b, seed, (T, H, W))


def _clone(tac: TactileInputs) -> TactileInputs:
    return TactileInputs(tuple(r.clone() for r in tac.readings), tac.centroids.clone(),
                         tac.valid.clone())


@torch.no_grad()
def test_shape_and_input_errors(base):
    x, text, tac = _batch()
    out = base(x, torch.tensor([700.0, 200.0]), text, 12, tac)
    assert out.shape == (2, Z, T, H, W) and out.dtype == torch.float64
    with pytest.raises(ValueError, match="hidden_states"):
        base(x[:, :-1], 500.0, text, 12, tac)
    with pytest.raises(ValueError, match="observed_k"):
        base(x, 500.0, text, 13, tac)
    with pytest.raises(ValueError, match="encoder_hidden_states"):
        base(x, 500.0, text[:1], 12, tac)


@torch.no_grad()
def test_later_chunk_never_reaches_earlier_outputs(trained):
    """K = 12 -> m = 3: chunks {0..3}, {4..7}, {8..11}, {12}. Perturb every input channel of
    chunk 2 (and its tactile centroid): chunks 0 and 1 stay bit-identical."""
    x, text, tac = _batch()
    ref = trained(x, 600.0, text, 12, tac)
    x2 = x.clone()
    x2[:, :, 8:12] += torch.randn_like(x2[:, :, 8:12])
    tac2 = _clone(tac)
    tac2.centroids[:, 8:12] = torch.rand_like(tac2.centroids[:, 8:12])
    out = trained(x2, 600.0, text, 12, tac2)
    assert torch.equal(out[:, :, :8], ref[:, :, :8])
    assert not torch.allclose(out[:, :, 8:], ref[:, :, 8:])  # the test can see a change
    x3 = x.clone()
    x3[:, :, 5] += 1.0  # chunk 1 does reach chunk 2
    assert not torch.allclose(trained(x3, 600.0, text, 12, tac)[:, :, 8:], ref[:, :, 8:])


@torch.no_grad()
def test_tactile_after_k_has_no_effect_at_all(trained):
    x, text, tac = _batch()
    k = torch.tensor([12, 20])
    ref = trained(x, 500.0, text, k, tac)
    tac2 = _clone(tac)
    for s, ks in enumerate(k.tolist()):
        for h in range(2):
            tac2.readings[h][s, ks + 1:] = torch.randn_like(tac2.readings[h][s, ks + 1:]) * 5
        m = ks // 4
        tac2.centroids[s, m + 1:] = torch.rand_like(tac2.centroids[s, m + 1:])
        tac2.valid[s, m + 1:] = ~tac2.valid[s, m + 1:]
    assert torch.equal(trained(x, 500.0, text, k, tac2), ref)
    tac3 = _clone(tac)
    tac3.readings[0][:, 12] += 1.0  # frame K itself is observed and does matter
    assert not torch.allclose(trained(x, 500.0, text, k, tac3), ref)


@torch.no_grad()
def test_at_initialisation_tactile_and_skeleton_have_no_effect(base):
    x, text, tac = _batch()
    ref = base(x, 400.0, text, 12, None)
    assert torch.equal(base(x, 400.0, text, 12, tac), ref)
    tac2 = _clone(tac)
    tac2.readings[0].normal_()
    tac2.centroids.uniform_()
    assert torch.equal(base(x, 400.0, text, 12, tac2), ref)
    x2 = x.clone()
    x2[:, CFG.pretrained_in_channels:] = torch.randn_like(x2[:, CFG.pretrained_in_channels:])
    assert torch.equal(base(x2, 400.0, text, 12, tac), ref)


@torch.no_grad()
def test_lambda_zero_equals_pathway_free(trained):
    x, text, tac = _batch()
    with_touch = trained(x, 300.0, text, 12, tac)
    without = trained(x, 300.0, text, 12, None)
    assert not torch.allclose(with_touch, without)
    model = copy.deepcopy(trained)
    model.tactile.set_scale(0.0)
    assert torch.equal(model(x, 300.0, text, 12, tac), without)


@torch.no_grad()
def test_observed_frames_run_at_timestep_zero(trained):
    x, text, tac = _batch(b=1)
    t = torch.full((1, T), 800.0, dtype=torch.float64)
    ref = trained(x, t, text, 12, tac)
    t2 = t.clone()
    t2[:, :4] = 123.0  # observed frames' timestep is forced to 0
    assert torch.equal(trained(x, t2, text, 12, tac), ref)
    assert torch.equal(trained(x, 800.0, text, 12, tac), ref)


@torch.no_grad()
def test_observed_cache_equals_full_forward_for_two_branches(trained):
    x, text, tac = _batch(b=2)  # two prompt branches, same clip
    x[1] = x[0]
    tac = TactileInputs.cat([TactileInputs(tuple(r[:1] for r in tac.readings),
                                           tac.centroids[:1], tac.valid[:1])] * 2)
    cache = trained.encode_observed(x, text, 12, tac)
    assert len(cache.kv) == CFG.transformer.num_layers and cache.num_tokens == 4 * HW
    for step, t in enumerate((900.0, 450.0, 30.0)):
        x_t = x.clone()
        x_t[:, :Z, 4:] = torch.randn_like(x_t[:, :Z, 4:])  # a new noisy state each step
        full = trained(x_t, t, text, 12, tac)
        cached = trained(x_t, t, text, 12, tac, observed_cache=cache)
        assert torch.allclose(cached[:, :, 4:], full[:, :, 4:], atol=1e-10, rtol=0)
        assert torch.equal(cached[:, :, :4], torch.zeros_like(cached[:, :, :4]))
    assert not torch.allclose(full[0], full[1])  # the branches differ through the prompt
    with pytest.raises(ValueError, match="observed cache"):
        trained(x, 100.0, text, 8, tac, observed_cache=cache)
    with pytest.raises(ValueError, match="one K"):
        trained.encode_observed(x, text, torch.tensor([8, 12]), tac)


@torch.no_grad()
def test_per_sample_observation_lengths(trained):
    x, text, tac = _batch(b=2)
    k = torch.tensor([4, 16])
    both = trained(x, 500.0, text, k, tac)
    for s in range(2):
        one = trained(x[s:s + 1], 500.0, text[s:s + 1], int(k[s]),
                      TactileInputs(tuple(r[s:s + 1] for r in tac.readings),
                                    tac.centroids[s:s + 1], tac.valid[s:s + 1]))
        assert torch.allclose(both[s:s + 1], one, atol=1e-10, rtol=0)


@torch.no_grad()
def test_single_chunk_loop_equals_diffusers_forward(trained):
    """With every frame in one chunk, the wrapper's loop is the diffusers forward with
    per-token timesteps (TI2V path), run by a separate stock model with the same weights."""
    x, text, _ = _batch()
    ref_model = WanTransformer3DModel(**CFG.diffusers_kwargs()).double().eval()
    ref_model.load_state_dict(trained.transformer.state_dict())
    frame_t = torch.rand(2, T, dtype=torch.float64) * 1000
    ref = ref_model(x, frame_t.repeat_interleave(HW, 1), text, return_dict=False)[0]
    out = trained.forward_frames(x, frame_t, text, torch.tensor([T - 1, T - 1]), None,
                                 chunks=torch.zeros(2, T, dtype=torch.long))
    assert torch.allclose(out, ref, atol=1e-10, rtol=0)


def test_gradient_checkpointing_gives_the_same_gradients(trained):
    x, text, tac = _batch(b=1)
    grads = []
    for ckpt in (False, True):
        model = copy.deepcopy(trained).train()
        if ckpt:
            model.transformer.enable_gradient_checkpointing()
        out = model(x, 500.0, text, 8, tac)
        out.square().mean().backward()
        grads.append([p.grad.clone() for p in model.parameters() if p.grad is not None])
    assert len(grads[0]) == len(grads[1]) > 0
    for a, b in zip(*grads):
        assert torch.allclose(a, b, atol=1e-10, rtol=0)


# ------------------------------------------------------- variants behind the same interface
def _variant(name, base):
    cfg = ModelConfig.from_dict({**CFG.to_dict(), "tactile": {**CFG.to_dict()["tactile"],
                                                               "variant": name}})
    model = DTWMTransformer(cfg, copy.deepcopy(base.transformer)).double().eval()
    _randomize(model.tactile, 7, scale=0.5)
    return model


@pytest.mark.parametrize("name", ["vtwm", "feelworld", "touchworld", "contact_bit"])
@torch.no_grad()
def test_variants_are_causal_and_cacheable(name, base):
    model = _variant(name, base)
    x, text, tac = _batch()
    ref = model(x, 600.0, text, 12, tac)
    assert not torch.allclose(ref, model(x, 600.0, text, 12, None))  # the pathway is live
    x2, tac2 = x.clone(), _clone(tac)
    x2[:, :, 8:] += 1.0
    for h in range(2):
        tac2.readings[h][:, 13:] += 3.0  # after K
    tac2.centroids[:, 4:] = torch.rand_like(tac2.centroids[:, 4:])
    out = model(x2, 600.0, text, 12, tac2)
    assert torch.equal(out[:, :, :8], ref[:, :, :8])
    cache = model.encode_observed(x, text, 12, tac)
    cached = model(x, 600.0, text, 12, tac, observed_cache=cache)
    assert torch.allclose(cached[:, :, 4:], ref[:, :, 4:], atol=1e-10, rtol=0)


@torch.no_grad()
def test_vtwm_tokens_join_their_chunk(base):
    """K = 8 (m = 2): chunk 1 = latents 3..6, chunk 2 = latents 7..10. Perturbing the
    appended tokens of latents >= 7 changes chunk 2 onwards and nothing before it."""
    model = _variant("vtwm", base)
    x, text, tac = _batch(b=1)
    ref = model(x, 500.0, text, 8, tac)
    original = model.tactile.extra_tokens

    def perturbed(state):
        extra = original(state)
        late = (extra.latent_frame >= 7).unsqueeze(-1)  # (B, 2T, 1)
        noise = torch.randn(extra.tokens.shape, generator=torch.Generator().manual_seed(2),
                            dtype=extra.tokens.dtype)
        return type(extra)(extra.tokens + noise * late, extra.latent_frame)

    model.tactile.extra_tokens = perturbed
    out = model(x, 500.0, text, 8, tac)
    assert torch.equal(out[:, :, :7], ref[:, :, :7])
    assert not torch.allclose(out[:, :, 7:], ref[:, :, 7:])

"""Sampler: shapes, seeded determinism, observed latents held clean, cached == naive."""

from __future__ import annotations

import pytest
import torch
from pipeline_factory import make_sample, perturb_model, tiny_pipeline

from dtwm_data.clip_window import window_from_clip
from dtwm_model.inference.sampler import DTWMSampler
from dtwm_model.network.inputs import InputBuilder
from dtwm_model.network.pipeline_config import SamplerConfig


@pytest.fixture(scope="module")
def setup():
    cfg, model, codec, text, stats = tiny_pipeline()
    perturb_model(model)  # non-zero skeleton channels and injector: every path is exercised
    model.eval()
    builder = InputBuilder(codec, stats, (cfg.height, cfg.width), pathway=model.tactile)
    inputs = builder.window_inputs(window_from_clip(make_sample(0)), 12)
    emb = text([inputs.prompts[0], cfg.sampler.negative_prompt])
    return model, inputs, emb[:1], emb[1:]


def run(setup, **kw):
    model, inputs, pos, neg = setup
    cfg = SamplerConfig(num_inference_steps=4, **kw)
    return DTWMSampler(cfg)(model, inputs, pos, neg)


def test_shapes_determinism_and_clean_observed(setup):
    model, inputs, pos, neg = setup
    a, b = run(setup, seed=3), run(setup, seed=3)
    assert a.latents.shape == inputs.reference.shape == (1, model.cfg.latent_channels, 13, 12, 16)
    torch.testing.assert_close(a.latents, b.latents, rtol=0, atol=0)
    assert not torch.allclose(a.latents, run(setup, seed=4).latents)
    torch.testing.assert_close(a.latents[:, :, :4], inputs.reference[:, :, :4], rtol=0, atol=0)
    assert torch.isfinite(a.latents).all()
    assert a.timings["model_calls"] == 4  # one batched call (both branches) per step


def test_cached_batched_equals_naive(setup):
    fast = run(setup, use_kv_cache=True, batch_guidance=True)
    naive = run(setup, use_kv_cache=False, batch_guidance=False)
    assert naive.timings["model_calls"] == 8
    torch.testing.assert_close(fast.latents, naive.latents, rtol=1e-4, atol=1e-4)
    assert (fast.latents - naive.latents).abs().max() < 1e-4


def test_guidance_changes_the_result_and_scale_one_is_one_branch(setup):
    plain = run(setup, guidance_scale=1.0)
    assert plain.timings["model_calls"] == 4
    guided = run(setup, guidance_scale=6.0)
    assert not torch.allclose(plain.latents[:, :, 4:], guided.latents[:, :, 4:])



class _CountingEvent:
    """Set after ``n`` checks: sampling must stop at the next step boundary."""

    def __init__(self, n: int):
        self.n, self.checks = n, 0

    def is_set(self) -> bool:
        self.checks += 1
        return self.checks > self.n


def test_cancel_event_stops_sampling_between_steps(setup):
    from dtwm_model.inference.sampler import SamplingCancelled

    model, inputs, pos, neg = setup
    event = _CountingEvent(2)
    with pytest.raises(SamplingCancelled):
        DTWMSampler(SamplerConfig(num_inference_steps=4))(model, inputs, pos, neg, cancel=event)
    assert event.checks == 3  # two steps ran, the third was refused
    never = _CountingEvent(10**6)
    out = DTWMSampler(SamplerConfig(num_inference_steps=4))(model, inputs, pos, neg, cancel=never)
    assert out.timings["model_calls"] == 4 and never.checks == 4


def test_one_step_skips_the_cache_and_agrees_with_the_cached_path(setup, monkeypatch):
    model, inputs, pos, neg = setup
    cached = DTWMSampler(SamplerConfig(num_inference_steps=1, guidance_scale=1.0))
    # the cached path, forced, as the reference for the one full forward
    cache = model.encode_observed(inputs.model_input(inputs.reference), pos, 12, inputs.tactile)
    t = torch.full((1,), 1000.0)
    x = cached.initial_noise(inputs.reference.shape, torch.Generator().manual_seed(0), "cpu", torch.float32)
    x = torch.where(inputs.observed_mask(), inputs.reference, x)
    with torch.no_grad():
        ref = model(inputs.model_input(x), t, pos, 12, tactile=inputs.tactile, observed_cache=cache)
        full = model(inputs.model_input(x), t, pos, 12, tactile=inputs.tactile)
    predicted = ~inputs.observed_mask().expand_as(ref)
    torch.testing.assert_close(full[predicted], ref[predicted], rtol=1e-4, atol=1e-4)
    calls = []
    monkeypatch.setattr(type(model), "encode_observed", lambda *a, **k: calls.append(1))
    out = cached(model, inputs, pos, None, generator=torch.Generator().manual_seed(0))
    assert not calls and out.timings["model_calls"] == 1 and "step_1" in out.timings
    assert out.timings["step_1"] <= out.timings["denoise"]


@pytest.mark.parametrize("kw", [dict(use_kv_cache=True, batch_guidance=True),
                                dict(use_kv_cache=False, batch_guidance=False)])
def test_tactile_state_is_prepared_once_per_prediction(setup, monkeypatch, kw):
    """The pathway's state is prepared once per guidance branch, not at every step, and the
    result is identical to preparing it inside every model call (the former behaviour)."""
    model = setup[0]
    calls = []
    prepare = model.tactile.prepare
    monkeypatch.setattr(model.tactile, "prepare", lambda *a, **k: calls.append(1) or prepare(*a, **k))
    once = run(setup, seed=5, **kw)
    branches = 1 if kw["batch_guidance"] else 2
    assert len(calls) == branches
    calls.clear()
    # hand the raw TactileInputs through: every model call prepares its own state again
    monkeypatch.setattr(model, "prepare_tactile", lambda tactile, *a: tactile)
    every = run(setup, seed=5, **kw)
    assert len(calls) == branches * (4 + int(kw["use_kv_cache"])) > branches
    torch.testing.assert_close(once.latents, every.latents, rtol=0, atol=0)


def test_a_prepared_state_is_refused_for_another_k(setup):
    model, inputs, pos, _ = setup
    x = inputs.model_input(inputs.reference)
    state = model.prepare_tactile(inputs.tactile, x, 12)
    with torch.no_grad():
        model(x, torch.tensor([500.0]), pos, 12, tactile=state)
        with pytest.raises(ValueError, match="tactile state was prepared for"):
            model(x, torch.tensor([500.0]), pos, 8, tactile=state)

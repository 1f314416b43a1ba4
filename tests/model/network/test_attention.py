"""Block-causal attention: chunk layout, plan (segments vs mask), processor vs diffusers."""

from __future__ import annotations

import torch
from diffusers.models.transformers.transformer_wan import WanAttention, WanAttnProcessor

from dtwm_model.network.attention import AttentionPlan, BlockCausalAttnProcessor, BlockCausalContext, latent_chunk_index


def test_chunk_index_layout():
    c = latent_chunk_index(13, torch.tensor([3, 0, 10]), 4)
    assert c[0].tolist() == [0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3]
    assert c[1].tolist() == [0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3]
    assert c[2].tolist() == [0] * 11 + [1, 1]


def _naive(q, k, v, allowed):
    """Reference masked softmax attention; q (B, Sq, H, D), allowed (B, Sq, Sk)."""
    s = torch.einsum("bqhd,bkhd->bhqk", q, k) / q.shape[-1] ** 0.5
    s = s.masked_fill(~allowed.unsqueeze(1), float("-inf"))
    return torch.einsum("bhqk,bkhd->bqhd", s.softmax(-1), v)


def _qkv(b, s, seed=0):
    g = torch.Generator().manual_seed(seed)
    return [torch.randn(b, s, 2, 8, generator=g, dtype=torch.float64) for _ in range(3)]


def test_segments_and_mask_equal_reference():
    chunks = latent_chunk_index(7, torch.tensor([2, 2]), 2).repeat_interleave(3, 1)  # (2, 21)
    q, k, v = _qkv(2, 21)
    allowed = chunks.unsqueeze(1) <= chunks.unsqueeze(2)
    seg = AttentionPlan.build(chunks, chunks)
    msk = AttentionPlan.build(chunks, chunks, force_mask=True)
    assert seg.segments is not None and seg.mask is None and msk.mask is not None
    ref = _naive(q, k, v, allowed)
    assert torch.allclose(seg.attend(q, k, v), ref, atol=1e-12)
    assert torch.allclose(msk.attend(q, k, v), ref, atol=1e-12)


def test_mixed_observation_lengths_use_a_mask():
    chunks = latent_chunk_index(7, torch.tensor([2, 4]), 2).repeat_interleave(3, 1)
    plan = AttentionPlan.build(chunks, chunks)
    assert plan.mask is not None
    q, k, v = _qkv(2, 21, seed=3)
    out = plan.attend(q, k, v)
    single = AttentionPlan.build(chunks[1:], chunks[1:]).attend(q[1:], k[1:], v[1:])
    assert torch.allclose(out[1:], single, atol=1e-12)


def test_unsorted_appended_tokens_use_a_mask_and_respect_chunks():
    video = latent_chunk_index(5, torch.tensor([1]), 2).repeat_interleave(2, 1)  # (1, 10)
    extra = torch.tensor([[0, 1, 2]])
    chunks = torch.cat([video, extra], 1)
    plan = AttentionPlan.build(chunks, chunks)
    assert plan.mask is not None
    q, k, v = _qkv(1, 13, seed=4)
    v2 = v.clone()
    v2[:, -1] += 1.0  # the chunk-2 appended token
    a, b = plan.attend(q, k, v), plan.attend(q, k, v2)
    early = (chunks[0] < 2)
    assert torch.equal(a[:, early], b[:, early])
    assert not torch.equal(a[:, ~early], b[:, ~early])


def _attn():
    torch.manual_seed(0)
    return WanAttention(dim=16, heads=2, dim_head=8, eps=1e-6, processor=WanAttnProcessor()
                        ).double()


def test_processor_without_plan_matches_diffusers():
    attn = _attn()
    x = torch.randn(2, 12, 16, dtype=torch.float64)
    rope = (torch.randn(1, 12, 1, 8, dtype=torch.float64), torch.randn(1, 12, 1, 8,
                                                                       dtype=torch.float64))
    ref = attn(x, None, None, rope)
    attn.set_processor(BlockCausalAttnProcessor(BlockCausalContext(), 0))
    assert torch.allclose(attn(x, None, None, rope), ref, atol=1e-12)


def test_record_then_cached_equals_full():
    attn = _attn()
    ctx = BlockCausalContext()
    attn.set_processor(BlockCausalAttnProcessor(ctx, 5))
    chunks = latent_chunk_index(5, torch.tensor([1, 1]), 2).repeat_interleave(3, 1)  # (2, 15)
    x = torch.randn(2, 15, 16, dtype=torch.float64)
    ctx.set(AttentionPlan.build(chunks, chunks))
    full = attn(x, None, None, None)
    n_obs = 6
    kv = {}
    ctx.set(AttentionPlan.build(chunks[:, :n_obs], chunks[:, :n_obs]), "record", kv)
    obs = attn(x[:, :n_obs], None, None, None)
    assert set(kv) == {5}
    ctx.set(AttentionPlan.build(chunks[:, n_obs:], chunks), "cached", kv)
    pred = attn(x[:, n_obs:], None, None, None)
    assert torch.allclose(torch.cat([obs, pred], 1), full, atol=1e-12)

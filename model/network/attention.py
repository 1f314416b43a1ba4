"""Block-causal self-attention for Wan blocks, with an observed-block key/value cache.

diffusers' ``WanTransformerBlock`` calls ``attn1(x, None, None, rotary_emb)``: no mask can be
passed in, so ``BlockCausalAttnProcessor`` reads it from a shared ``BlockCausalContext`` that
the wrapper (``DTWMTransformer``) fills before running the blocks. Without a plan in the
context the processor computes exactly what diffusers' ``WanAttnProcessor`` computes.

Chunks: latent frames 0..m are chunk 0 (the observed block), then chunks of C = 4 latent
frames. A query of chunk c sees keys of chunks <= c. When every sample of the batch has the
same layout and tokens are ordered by chunk (always true for video tokens), chunk c's queries
see a prefix of the keys, so attention runs per chunk on key prefixes with no mask (flash /
memory-efficient kernels stay usable); otherwise a boolean (B, 1, Sq, Sk) mask is used.

Cache modes of the context: ``"full"`` (plain), ``"record"`` (store each layer's rotated keys
and values of the tokens being run -- the observed block), ``"cached"`` (prepend the stored
keys / values to the current ones, so only the predicted tokens run).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch

from .library_imports import _get_qkv_projections, dispatch_attention_fn

MODES = ("full", "record", "cached")


def latent_chunk_index(num_latents: int, last_observed: torch.Tensor, chunk_latents: int
                       ) -> torch.Tensor:
    """(B, T) long chunk of each latent frame: 0 for t <= m, else 1 + (t - m - 1) // C."""
    m = last_observed.reshape(-1, 1).long()
    t = torch.arange(num_latents, device=m.device).unsqueeze(0)  # (1, T)
    return torch.where(t <= m, torch.zeros_like(t), 1 + (t - m - 1).clamp(min=0) // chunk_latents)


def _is_sorted(x: torch.Tensor) -> bool:
    return bool((x[:, 1:] >= x[:, :-1]).all()) if x.shape[1] > 1 else True


@dataclass
class AttentionPlan:
    """Which keys each query may see, from per-token chunk indices.

    ``q_chunk`` (B, Sq), ``k_chunk`` (B, Sk). Exactly one of ``segments`` (list of
    (q_start, q_stop, k_stop): queries q_start:q_stop see keys :k_stop) or ``mask``
    ((B, 1, Sq, Sk) bool, True = may attend) is set.
    """

    q_chunk: torch.Tensor
    k_chunk: torch.Tensor
    segments: list[tuple[int, int, int]] | None = None
    mask: torch.Tensor | None = None

    @classmethod
    def build(cls, q_chunk: torch.Tensor, k_chunk: torch.Tensor,
              force_mask: bool = False) -> "AttentionPlan":
        uniform = bool((q_chunk == q_chunk[:1]).all()) and bool((k_chunk == k_chunk[:1]).all())
        if uniform and not force_mask and _is_sorted(q_chunk) and _is_sorted(k_chunk):
            q, k = q_chunk[0], k_chunk[0]
            segments = []
            for c in torch.unique_consecutive(q).tolist():
                idx = (q == c).nonzero().flatten()
                segments.append((int(idx[0]), int(idx[-1]) + 1, int((k <= c).sum())))
            return cls(q_chunk, k_chunk, segments=segments)
        mask = k_chunk.unsqueeze(1) <= q_chunk.unsqueeze(2)  # (B, Sq, Sk)
        return cls(q_chunk, k_chunk, mask=mask.unsqueeze(1))  # (B, 1, Sq, Sk)

    def attend(self, query: torch.Tensor, key: torch.Tensor, value: torch.Tensor,
               backend=None) -> torch.Tensor:
        """query (B, Sq, heads, hd), key/value (B, Sk, heads, hd) -> (B, Sq, heads, hd)."""
        if self.mask is not None:
            return dispatch_attention_fn(query, key, value, attn_mask=self.mask, backend=backend)
        outs = [dispatch_attention_fn(query[:, q0:q1], key[:, :k1], value[:, :k1],
                                      backend=backend)
                for q0, q1, k1 in self.segments]
        return outs[0] if len(outs) == 1 else torch.cat(outs, dim=1)


@dataclass
class BlockCausalContext:
    """State shared by the processors of one model: plan, cache mode and cached K/V."""

    plan: AttentionPlan | None = None
    mode: str = "full"
    kv: dict[int, tuple[torch.Tensor, torch.Tensor]] = field(default_factory=dict)

    def set(self, plan: AttentionPlan | None, mode: str = "full",
            kv: dict[int, tuple[torch.Tensor, torch.Tensor]] | None = None) -> None:
        if mode not in MODES:
            raise ValueError(f"attention mode {mode!r} not in {MODES}")
        self.plan, self.mode = plan, mode
        self.kv = {} if kv is None else kv

    def reset(self) -> None:
        self.set(None, "full", None)


def apply_rotary_emb(x: torch.Tensor, freqs_cos: torch.Tensor, freqs_sin: torch.Tensor
                     ) -> torch.Tensor:
    """Wan's interleaved rotary embedding (same arithmetic as diffusers' WanAttnProcessor)."""
    x1, x2 = x.unflatten(-1, (-1, 2)).unbind(-1)  # (B, S, heads, hd/2) each
    cos = freqs_cos[..., 0::2]
    sin = freqs_sin[..., 1::2]
    out = torch.empty_like(x)
    out[..., 0::2] = x1 * cos - x2 * sin
    out[..., 1::2] = x1 * sin + x2 * cos
    return out.type_as(x)


class BlockCausalAttnProcessor:
    """Self-attention processor for ``attn1`` of block ``layer_index``, reading ``context``."""

    _attention_backend = None
    _parallel_config = None

    def __init__(self, context: BlockCausalContext, layer_index: int):
        self.context = context
        self.layer_index = layer_index

    def __call__(self, attn, hidden_states: torch.Tensor,
                 encoder_hidden_states: torch.Tensor | None = None,
                 attention_mask: torch.Tensor | None = None,
                 rotary_emb: tuple[torch.Tensor, torch.Tensor] | None = None) -> torch.Tensor:
        if encoder_hidden_states is not None or attn.add_k_proj is not None:
            raise ValueError("BlockCausalAttnProcessor is for self-attention (attn1) only")
        query, key, value = _get_qkv_projections(attn, hidden_states, None)
        query = attn.norm_q(query).unflatten(2, (attn.heads, -1))  # (B, S, heads, hd)
        key = attn.norm_k(key).unflatten(2, (attn.heads, -1))
        value = value.unflatten(2, (attn.heads, -1))
        if rotary_emb is not None:
            query = apply_rotary_emb(query, *rotary_emb)
            key = apply_rotary_emb(key, *rotary_emb)

        ctx = self.context
        if ctx.mode == "record":
            ctx.kv[self.layer_index] = (key, value)
        elif ctx.mode == "cached":
            if self.layer_index not in ctx.kv:
                raise RuntimeError(f"observed cache has no keys for block {self.layer_index}")
            k0, v0 = ctx.kv[self.layer_index]
            key = torch.cat([k0.to(key.dtype), key], dim=1)  # (B, S_obs + S, heads, hd)
            value = torch.cat([v0.to(value.dtype), value], dim=1)

        if ctx.plan is None:
            if ctx.mode == "cached":
                raise RuntimeError("cached attention needs a plan")
            out = dispatch_attention_fn(query, key, value, attn_mask=attention_mask,
                                        backend=self._attention_backend)
        else:
            out = ctx.plan.attend(query, key, value, backend=self._attention_backend)
        out = out.flatten(2, 3).type_as(query)  # (B, S, heads * hd)
        out = attn.to_out[0](out)
        return attn.to_out[1](out)

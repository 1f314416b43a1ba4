"""Analytic matmul FLOPs of one DTWM forward, from the configs (the floor ``gpu_check`` divides by).

Counted are the multiply-adds of every matrix product (2 FLOPs each), the convention of
``torch.utils.flop_counter.FlopCounterMode``, which counts the same ops (``mm``, ``addmm``,
``bmm``, convolutions, scaled-dot-product attention) and against which
``tests/benchmarks/test_gpu_check.py`` checks this model. Norms, rotary phases, modulation and
softmax are elementwise and left out: they are memory-bound, a few per cent of the time at
most, and no peak-FLOP figure covers them. Per block (d = heads x head_dim, f = FFN width,
S = query tokens, P = allowed (query, key) pairs, L = text tokens):

    self-attention projections q, k, v, out     4 x 2 S d^2
    self-attention scores and values            2 x 2 P d       (P = S^2 without the mask)
    cross-attention q, out / k, v of the text   2 x 2 S d^2  +  2 x 2 L d^2
    cross-attention scores and values           2 x 2 S L d
    feed-forward                                2 x 2 S d f

plus, once per forward: the patch embedding (2 S (C p_t p_h p_w) d), the text embedder
(2 L (text_dim d + d^2)), the time embedder and its 6 d projection per latent frame, the
output projection (2 S d z p_t p_h p_w), the tactile injector after each injection block
(2 x 2 d^2 per latent frame for the two hands' embeddings, 2 x 2 S d to spread them over the
footprints) and the tactile embedding of the readings (2 x 49 x N_h x d per hand).

Block-causal attention: chunk 0 is latents 0..m, then chunks of C latents; a query of chunk c
sees the keys of chunks <= c, so P = sum over chunks of (query tokens of c) x (keys of
chunks <= c). The cached call (``DTWMTransformer._forward_cached``) runs only the predicted
tokens against the stored keys of the observed block (``mode='cached'``);
``encode_observed`` runs the observed block alone (``mode='record'``).
"""

from __future__ import annotations

from dataclasses import dataclass

MODES = ("full", "record", "cached")


@dataclass(frozen=True)
class TokenLayout:
    """Where the tokens of one forward come from: the latent grid and the observed block."""

    latent_frames: int
    """T, latent frames of the clip (13)."""
    tokens_per_frame: int
    """Transformer tokens per latent frame (h / p_h x w / p_w)."""
    last_observed: int
    """m = K / 4, the last latent frame of the observed block."""
    chunk_latents: int
    """C, latent frames per predicted chunk."""

    def chunk_frames(self) -> list[int]:
        """Latent frames per chunk: m + 1, then C at a time (the last one may be short)."""
        sizes, left = [self.last_observed + 1], self.latent_frames - self.last_observed - 1
        while left > 0:
            sizes.append(min(self.chunk_latents, left))
            left -= sizes[-1]
        return sizes

    def queries_and_pairs(self, mode: str) -> tuple[int, int]:
        """(query tokens S, allowed query-key pairs P) of one sample in ``mode``."""
        if mode not in MODES:
            raise ValueError(f"mode {mode!r} not in {MODES}")
        n = self.tokens_per_frame
        chunks = [c * n for c in self.chunk_frames()]
        if mode == "record":
            chunks = chunks[:1]
        keys, pairs, queries = 0, 0, 0
        for i, size in enumerate(chunks):
            keys += size
            if mode == "cached" and i == 0:
                continue  # the observed block's keys are read, its queries are not run
            pairs += size * keys
            queries += size
        return queries, pairs


def layout_of(cfg, observed_k: int) -> TokenLayout:
    """The token layout of a ``DTWMConfig`` at last observed pixel frame ``observed_k``."""
    from dtwm_data import keys

    th, tw = cfg.token_hw
    return TokenLayout(latent_frames=keys.LATENT_FRAMES, tokens_per_frame=th * tw,
                       last_observed=observed_k // keys.TEMPORAL_GROUP,
                       chunk_latents=cfg.model.chunk_latents)


def forward_flops(cfg, observed_k: int, mode: str = "full", batch: int = 1,
                  text_tokens: int | None = None, tactile: bool = True) -> dict[str, float]:
    """Matmul FLOPs of one forward of ``DTWMTransformer`` by part, and their ``total``.

    ``cfg`` a ``DTWMConfig``; ``batch`` samples (2 for batched guidance); ``text_tokens``
    defaults to the text context length; ``tactile`` counts the pathway (readings given)."""
    mc, tc = cfg.model, cfg.model.transformer
    d, f = tc.inner_dim, tc.ffn_dim
    lay = layout_of(cfg, observed_k)
    s, p = lay.queries_and_pairs(mode)
    length = cfg.text.max_length if text_tokens is None else text_tokens
    p_t, p_h, p_w = tc.patch_size
    patch = p_t * p_h * p_w
    frames = lay.latent_frames if mode == "full" else (
        lay.last_observed + 1 if mode == "record" else lay.latent_frames - lay.last_observed - 1)
    parts = {
        "self_attn_proj": 8 * s * d * d,
        "self_attn_core": 4 * p * d,
        "cross_attn_proj": 4 * s * d * d + 4 * length * d * d,
        "cross_attn_core": 4 * s * length * d,
        "ffn": 4 * s * d * f,
    }
    parts = {k: v * tc.num_layers for k, v in parts.items()}
    parts["patch_embedding"] = 2 * s * mc.in_channels * patch * d
    parts["text_embedder"] = 2 * length * (tc.text_dim * d + d * d)
    parts["time_embedder"] = 2 * frames * (tc.freq_dim * d + d * d + d * 6 * d)
    # encode_observed stops after the blocks: it keeps keys and values, no output
    parts["proj_out"] = 0 if mode == "record" else 2 * s * d * mc.out_channels * patch
    if tactile:
        from dtwm_data import keys

        injections = len([b for b in mc.tactile.injection_blocks if b < tc.num_layers])
        # the injector maps the two hands' embeddings of each latent frame (not each token),
        # then spreads them over the tokens through the footprint (a sum over the two hands)
        # a cached step runs the predicted frames alone, where the footprint is exactly zero
        # after K: the pathway skips them (``inject``'s ``last_injected``)
        parts["tactile_injector"] = 0 if mode == "cached" else \
            injections * (2 * frames * 2 * d * d + 2 * s * 2 * d)
        parts["tactile_embedding"] = 2 * keys.CLIP_FRAMES * sum(mc.tactile.num_channels) * d
    parts = {k: float(v * batch) for k, v in parts.items()}
    parts["total"] = sum(parts.values())
    return parts


def prediction_flops(cfg, observed_k: int, steps: int, branches: int, cached: bool) -> float:
    """Matmul FLOPs of one prediction: ``steps`` denoising steps of ``branches`` guidance
    branches (2 with CFG), with the observed-block cache (one ``record`` pass per branch, then
    ``cached`` steps) or without it (full forwards). Batching the branches changes no FLOP."""
    if cached:
        return branches * (forward_flops(cfg, observed_k, "record")["total"]
                           + steps * forward_flops(cfg, observed_k, "cached")["total"])
    return branches * steps * forward_flops(cfg, observed_k, "full")["total"]


def floor_ms(flops: float, peak_tflops: float) -> float:
    """Milliseconds the FLOPs take at ``peak_tflops`` (the compute floor; no kernel is faster)."""
    return flops / (peak_tflops * 1e12) * 1e3

"""DTWMTransformer: the Wan2.2 backbone with the tactile pathway and block-causal prediction.

A thin wrapper around diffusers' ``WanTransformer3DModel`` (held as ``.transformer``, not
forked): it re-implements only the forward's loop -- patch embedding, rotary embedding, the
condition embedder with per-token timesteps (the Wan2.2 TI2V path), the blocks with the tactile
injector after the configured ones, ``norm_out`` / ``proj_out`` / unpatchify -- and installs a
block-causal attention processor on every self-attention (``attn1``). Everything else runs the
diffusers modules unchanged, so pretrained weights, LoRA (peft) and attention backends apply.

Public API (other modules rely on exactly this; see also ``config``, ``tactile``, ``loading``)
-------------------------------------------------------------------------------------------

Configs (``dtwm_model.network.config``)::

    ModelConfig(name, latent_channels=48, mask_channels=4, chunk_latents=4,
                transformer=TransformerConfig(...), tactile=TactileConfig(...), lora=LoRAConfig(...))
    ModelConfig.preset("full" | "tiny"); .to_dict() / ModelConfig.from_dict(d);
    .to_json(path=None) -> str / ModelConfig.from_json(path_or_text); load_model_config(name_or_path)
    cfg.in_channels == 3 * z + 4   (z = latent_channels), cfg.pretrained_in_channels == 2 * z + 4
    cfg.out_channels == z, cfg.transformer.inner_dim == heads * head_dim (d)

Input channels of ``hidden_states`` (B, 3z + 4, T, H, W), in this order::

    [0, z)          noisy latents (observed frames: their clean latents)
    [z, z + 4)      observation mask (Wan2.2-Fun-InP layout)
    [z + 4, 2z + 4) reference latents
    [2z + 4, 3z + 4) encoded hand-skeleton video (black after frame K)

Model::

    model = build_model(cfg, pretrained=None | "<Wan2.2-Fun-5B-InP folder>")   # dtwm_model.network.loading
    apply_lora(model, cfg.lora)                   # rank 0 = dense full finetune (tiny preset)
    groups = trainable_parameter_groups(model)    # {"lora" | "transformer", "patch_embedding", "tactile"}

    out = model(hidden_states,                    # (B, 3z+4, T, H, W); H, W multiples of the patch
                timestep,                         # (B,) or (B, T) flow-matching timesteps in [0, 1000]
                encoder_hidden_states,            # (B, L, text_dim) prompt embeddings
                observed_k,                       # int or (B,) long: last observed PIXEL frame K
                tactile=None,                     # TactileInputs, TactileState or None (no tactile residual)
                observed_cache=None)              # ObservedCache from encode_observed, or None
    -> Tensor (B, z, T, H, W)                     # velocity, or x0 - reference for
                                                  # cfg.prediction 'x0_anchored' (parameterisation)

  * K must be a multiple of 4; m = K // 4; latent frames 0..m are the observed block. They always
    get timestep 0 (whatever ``timestep`` says for them); a (B,) ``timestep`` is the one timestep
    shared by every predicted latent frame, a (B, T) one gives one per latent frame.
  * Attention is block-causal: chunk 0 = latents 0..m, chunk c >= 1 = latents m+1+4(c-1) ..
    m+4c. A token attends inside its chunk and to earlier chunks. K may differ per sample.
  * ``tactile`` is built by the input builder (``dtwm_model.network.inputs``); see ``TactileInputs`` in
    ``dtwm_model.network.tactile``: per hand readings (B, 49, N_h) standardised, centroids (B, T, 2, 2)
    (y, x) in [0, 1] per latent frame, validity (B, T, 2). Readings after K are ignored and
    validity after m is forced to zero inside the pathway.

Observed-block K/V cache (sampling)::

    cache = model.encode_observed(hidden_states, encoder_hidden_states, observed_k, tactile)
    out = model(hidden_states, timestep, encoder_hidden_states, observed_k, tactile,
                observed_cache=cache)

  The observed block attends only to itself and is clean at timestep 0, so its per-layer keys /
  values are the same at every denoising step: ``encode_observed`` runs the blocks on frames
  0..m once and stores them; the cached call then runs only frames m+1..T-1 and returns frames
  0..m of the output as zeros (an Euler step then leaves the observed latents unchanged). The
  cache belongs to one batch: use B = 2 for the two guidance branches (conditional, negative
  prompt) and pass the same ``encoder_hidden_states``, ``observed_k`` (one K for the batch) and
  ``tactile`` to both calls. Outputs equal the full forward within float tolerance.

Tactile state once per prediction (sampling)::

    state = model.prepare_tactile(tactile, hidden_states, observed_k)   # a TactileState
    out = model(hidden_states, timestep, encoder_hidden_states, observed_k, tactile=state, ...)

  The pathway's state (embedding, footprints, VT-WM's tokens) depends on the inputs, the grid
  and K only, never on the noisy latents or the timestep, so ``tactile`` also takes the state
  computed once; outputs are identical to passing the ``TactileInputs`` at every call.

Lower-level entry (tests, diffusers-equivalence checks)::

    model.forward_frames(hidden_states, frame_timesteps (B, T), encoder_hidden_states,
                         last_observed (B,) long m, tactile=None, chunks=None (B, T) long)

  runs the full forward with the given per-frame timesteps (not forced to 0) and chunk indices
  (default ``latent_chunk_index``); with ``chunks`` all zero it equals diffusers'
  ``WanTransformer3DModel.forward`` with per-token timesteps.

Tactile variants (``TactileConfig.variant``; registered plug-ins in ``dtwm_model.network.variants``,
names from ``variant_names()``): dtwm, control, pathway_off, taxel_contact, contact_bit,
touchworld, feelworld, vtwm. A variant only
changes ``model.tactile``; VT-WM appends 2 T tokens (timestep 0, no rotary phase, their latent
frame's chunk) that the wrapper drops at the output.

Tactile controls (on ``model.tactile``, a ``TactilePathway``)::

    model.tactile.set_sigma(3.0)      # footprint width in latent cells; None -> 1.8 in
                                      # train(), 3.0 in eval() (TactileConfig.sigma_train/_eval)
    model.tactile.set_scale(0.0)      # lambda buffer; 0 disables the pathway exactly
    model.tactile.edit_pressure(pressure (F,2,21,21), onhand (2,21,21)) -> pressure
    model.tactile.edit_skeleton_video(video (F,H,W,3) uint8, pressure, observed_k) -> video
                                      # data-side static hooks (numpy), identity for DTWM

Gradient checkpointing: ``model.transformer.enable_gradient_checkpointing()`` (or
``TransformerConfig.gradient_checkpointing``); the loop re-enters each block through
``torch.utils.checkpoint`` whenever gradients are enabled.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn
from torch.utils.checkpoint import checkpoint

from .attention import AttentionPlan, BlockCausalAttnProcessor, BlockCausalContext, latent_chunk_index
from .config import ModelConfig
from .library_imports import WanTransformer3DModel
from .parameterisation import zero_output_layer
from .tactile import TactileInputs, TactilePathway, TactileState
from .variants import build_tactile_pathway


@dataclass
class ObservedCache:
    """Per-layer keys / values of the observed block for one batch (``encode_observed``)."""

    kv: dict[int, tuple[torch.Tensor, torch.Tensor]]
    last_observed: int
    batch_size: int
    grid_thw: tuple[int, int, int]
    num_tokens: int


@dataclass
class _Tokens:
    """A run of tokens through the blocks: hidden (B, S, d), per-token modulation, rope."""

    hidden: torch.Tensor
    temb: torch.Tensor  # (B, S, d)
    proj: torch.Tensor  # (B, S, 6, d)
    rope: tuple[torch.Tensor, torch.Tensor]  # (1, S, 1, hd) each
    chunk: torch.Tensor  # (B, S) long
    num_video: int  # the first num_video tokens are video tokens, the rest appended ones
    first_frame: int  # latent frame of the first video token


class DTWMTransformer(nn.Module):
    """Wan2.2 transformer + tactile pathway + block-causal attention (see module docstring)."""

    def __init__(self, cfg: ModelConfig, transformer: WanTransformer3DModel | None = None,
                 tactile: TactilePathway | None = None):
        super().__init__()
        self.cfg = cfg
        if transformer is None:
            transformer = WanTransformer3DModel(**cfg.diffusers_kwargs())
            zero_skeleton_channels(transformer, cfg)
            if cfg.prediction == "x0_anchored":
                zero_output_layer(transformer)
        _check_transformer(transformer, cfg)
        self.transformer = transformer
        self.tactile = tactile if tactile is not None else build_tactile_pathway(
            cfg.tactile, cfg.transformer.inner_dim)
        self.attention_context = BlockCausalContext()
        for i, block in enumerate(self.transformer.blocks):
            block.attn1.set_processor(BlockCausalAttnProcessor(self.attention_context, i))
        if cfg.transformer.gradient_checkpointing:
            self.transformer.enable_gradient_checkpointing()

    # ---------------------------------------------------------------- conditioning
    def _last_observed(self, observed_k, batch: int, num_latents: int) -> torch.Tensor:
        """(B,) long m = K / 4 on the model's device, validated."""
        device = self.transformer.patch_embedding.weight.device
        k = torch.as_tensor(observed_k, device=device).long().reshape(-1)
        if k.numel() == 1:
            k = k.expand(batch)
        group = self.cfg.tactile.temporal_group
        if k.numel() != batch or bool((k % group != 0).any()) or bool((k < 0).any()):
            raise ValueError(f"observed_k must be one or B={batch} non-negative multiples of "
                             f"{group}, got {k.tolist()}")
        m = k // group
        if bool((m >= num_latents).any()):
            raise ValueError(f"observed_k {k.tolist()} leaves nothing of {num_latents} latents")
        return m

    @staticmethod
    def _frame_timesteps(timestep, last_observed: torch.Tensor, num_latents: int
                         ) -> torch.Tensor:
        """(B, T) float timesteps per latent frame, observed frames at 0."""
        b = last_observed.shape[0]
        t = torch.as_tensor(timestep, device=last_observed.device, dtype=torch.float32)
        if t.ndim <= 1:
            t = t.reshape(-1, 1).expand(b, num_latents)  # one timestep for all predicted frames
        if tuple(t.shape) != (b, num_latents):
            raise ValueError(f"timestep must be (B,) or (B, T) = ({b}, {num_latents}), got "
                             f"{tuple(t.shape)}")
        frames = torch.arange(num_latents, device=t.device).unsqueeze(0)
        return torch.where(frames <= last_observed.unsqueeze(1), torch.zeros_like(t), t)

    def _conditions(self, frame_t: torch.Tensor, text: torch.Tensor):
        """Time embedding per latent frame (the TI2V path, computed once per frame instead of
        once per token: the same numbers). Returns temb (B, T, d), proj (B, T, 6, d), text."""
        temb, proj, text, _ = self.transformer.condition_embedder(
            frame_t.flatten(), text, None, timestep_seq_len=frame_t.shape[1])
        return temb, proj.unflatten(2, (6, -1)), text

    def _video_tokens(self, hidden_states: torch.Tensor, frame_t: torch.Tensor,
                      chunks: torch.Tensor, text: torch.Tensor, first: int, stop: int):
        """Tokens of latent frames first..stop-1. Returns (_Tokens, projected text)."""
        p_t, p_h, p_w = self.transformer.config.patch_size
        if p_t != 1:
            raise NotImplementedError("temporal patch size must be 1 (frames index chunks)")
        b, _, _, h, w = hidden_states.shape
        hw = (h // p_h) * (w // p_w)
        cos, sin = self.transformer.rope(hidden_states)  # (1, T*hw, 1, hd)
        rope = (cos[:, first * hw:stop * hw], sin[:, first * hw:stop * hw])
        x = self.transformer.patch_embedding(hidden_states[:, :, first:stop])  # (B, d, n, h', w')
        x = x.flatten(2).transpose(1, 2).contiguous()  # (B, n*hw, d)
        temb, proj, text = self._conditions(frame_t[:, first:stop], text)
        tokens = _Tokens(
            hidden=x, temb=temb.repeat_interleave(hw, dim=1),  # (B, n*hw, d)
            proj=proj.repeat_interleave(hw, dim=1),  # (B, n*hw, 6, d)
            rope=rope, chunk=chunks[:, first:stop].repeat_interleave(hw, dim=1),
            num_video=x.shape[1], first_frame=first)
        return tokens, text

    def _append_extra(self, tokens: _Tokens, state: TactileState | None, chunks: torch.Tensor,
                      text_raw: torch.Tensor, keep) -> _Tokens:
        """Append the pathway's extra tokens whose latent frame passes ``keep`` (timestep 0,
        no rotary phase)."""
        extra = self.tactile.extra_tokens(state)
        if extra is None:
            return tokens
        sel = keep(extra.latent_frame[0])  # (n,) bool, same layout for the whole batch
        if not bool(sel.any()):
            return tokens
        x = extra.tokens[:, sel].to(tokens.hidden.dtype)  # (B, n', d)
        frame_of = extra.latent_frame[:, sel]  # (B, n')
        zero_t = torch.zeros(x.shape[0], 1, device=x.device)
        temb, proj, _ = self._conditions(zero_t, text_raw)  # (B, 1, d), (B, 1, 6, d)
        n = x.shape[1]
        cos, sin = tokens.rope
        ones = torch.ones(1, n, 1, cos.shape[-1], dtype=cos.dtype, device=cos.device)
        return _Tokens(
            hidden=torch.cat([tokens.hidden, x], 1),
            temb=torch.cat([tokens.temb, temb.expand(-1, n, -1)], 1),
            proj=torch.cat([tokens.proj, proj.expand(-1, n, -1, -1)], 1),
            rope=(torch.cat([cos, ones], 1), torch.cat([sin, torch.zeros_like(ones)], 1)),
            chunk=torch.cat([tokens.chunk, torch.gather(chunks, 1, frame_of)], 1),
            num_video=tokens.num_video, first_frame=tokens.first_frame)

    # ------------------------------------------------------------------- block loop
    def _run_block(self, index: int, plan, mode, kv, hidden, text, proj, cos, sin):
        # The context is (re)set here so a checkpointed block recomputed in backward sees
        # the same plan as in forward.
        self.attention_context.set(plan, mode, kv)
        return self.transformer.blocks[index](hidden, text, proj, (cos, sin))

    def _blocks(self, tokens: _Tokens, text: torch.Tensor, state: TactileState | None,
                plan: AttentionPlan, mode: str = "full",
                kv: dict | None = None) -> torch.Tensor:
        hidden = tokens.hidden
        kv = {} if kv is None else kv
        use_ckpt = torch.is_grad_enabled() and self.transformer.gradient_checkpointing
        try:
            for i in range(len(self.transformer.blocks)):
                args = (i, plan, mode, kv, hidden, text, tokens.proj, *tokens.rope)
                if use_ckpt:
                    hidden = checkpoint(self._run_block, *args, use_reentrant=False)
                else:
                    hidden = self._run_block(*args)
                if state is not None and i in self.tactile.injection_blocks:
                    video = self.tactile.inject(i, hidden[:, :tokens.num_video], state,
                                                tokens.first_frame)
                    hidden = torch.cat([video, hidden[:, tokens.num_video:]], 1) \
                        if hidden.shape[1] > tokens.num_video else video
        finally:
            self.attention_context.reset()
        return hidden

    def _head(self, hidden: torch.Tensor, temb: torch.Tensor, b: int, n: int, h: int, w: int
              ) -> torch.Tensor:
        """norm_out / proj_out / unpatchify of (B, n*h*w, d) video tokens -> (B, z, n, H, W)."""
        tr = self.transformer
        table = tr.scale_shift_table.unsqueeze(0).to(temb.device)  # (1, 1, 2, d)
        shift, scale = (table + temb.unsqueeze(2)).chunk(2, dim=2)  # (B, S, 1, d) each
        shift, scale = shift.squeeze(2), scale.squeeze(2)
        hidden = (tr.norm_out(hidden.float()) * (1 + scale) + shift).type_as(hidden)
        hidden = tr.proj_out(hidden)  # (B, S, p_t p_h p_w z)
        p_t, p_h, p_w = tr.config.patch_size
        hidden = hidden.reshape(b, n, h, w, p_t, p_h, p_w, -1)  # (B, n, h, w, pt, ph, pw, z)
        hidden = hidden.permute(0, 7, 1, 4, 2, 5, 3, 6)  # (B, z, n, pt, h, ph, w, pw)
        return hidden.flatten(6, 7).flatten(4, 5).flatten(2, 3)  # (B, z, n pt, h ph, w pw)

    # -------------------------------------------------------------------- forward
    def _check_inputs(self, hidden_states: torch.Tensor, text: torch.Tensor) -> None:
        if hidden_states.ndim != 5 or hidden_states.shape[1] != self.cfg.in_channels:
            raise ValueError(f"hidden_states must be (B, {self.cfg.in_channels}, T, H, W), got "
                             f"{tuple(hidden_states.shape)}")
        _, p_h, p_w = self.transformer.config.patch_size
        if hidden_states.shape[3] % p_h or hidden_states.shape[4] % p_w:
            raise ValueError(f"latent H, W {tuple(hidden_states.shape[3:])} must be multiples "
                             f"of the patch ({p_h}, {p_w})")
        if text.ndim != 3 or text.shape[0] != hidden_states.shape[0] \
                or text.shape[2] != self.cfg.transformer.text_dim:
            raise ValueError(f"encoder_hidden_states must be (B={hidden_states.shape[0]}, L, "
                             f"{self.cfg.transformer.text_dim}), got {tuple(text.shape)}")

    def forward(self, hidden_states: torch.Tensor, timestep, encoder_hidden_states: torch.Tensor,
                observed_k, tactile: TactileInputs | TactileState | None = None,
                observed_cache: ObservedCache | None = None) -> torch.Tensor:
        self._check_inputs(hidden_states, encoder_hidden_states)
        b, _, t, h, w = hidden_states.shape
        m = self._last_observed(observed_k, b, t)
        frame_t = self._frame_timesteps(timestep, m, t)
        if observed_cache is not None:
            return self._forward_cached(hidden_states, frame_t, encoder_hidden_states, m,
                                        tactile, observed_cache)
        return self.forward_frames(hidden_states, frame_t, encoder_hidden_states, m, tactile)

    def forward_frames(self, hidden_states: torch.Tensor, frame_timesteps: torch.Tensor,
                       encoder_hidden_states: torch.Tensor, last_observed: torch.Tensor,
                       tactile: TactileInputs | TactileState | None = None,
                       chunks: torch.Tensor | None = None) -> torch.Tensor:
        """The full forward with explicit per-frame timesteps (B, T) (not forced to 0) and,
        optionally, explicit chunk indices (B, T) (default: ``latent_chunk_index``)."""
        b, _, t, h, w = hidden_states.shape
        _, p_h, p_w = self.transformer.config.patch_size
        grid = (h // p_h, w // p_w)
        if chunks is None:
            chunks = latent_chunk_index(t, last_observed, self.cfg.chunk_latents)
        state = self._prepare(tactile, grid, t, last_observed, b)
        tokens, text = self._video_tokens(hidden_states, frame_timesteps, chunks,
                                          encoder_hidden_states, 0, t)
        tokens = self._append_extra(tokens, state, chunks, encoder_hidden_states,
                                    lambda f: torch.ones_like(f, dtype=torch.bool))
        plan = AttentionPlan.build(tokens.chunk, tokens.chunk)
        hidden = self._blocks(tokens, text, state, plan)
        n = tokens.num_video
        return self._head(hidden[:, :n], tokens.temb[:, :n], b, t, *grid)

    def prepare_tactile(self, tactile: TactileInputs | None, hidden_states: torch.Tensor,
                        observed_k) -> TactileState | None:
        """The pathway's state for ``hidden_states``' batch and grid (its values are never
        read), to pass as ``tactile`` to every call of one prediction."""
        b, _, t, h, w = hidden_states.shape
        _, p_h, p_w = self.transformer.config.patch_size
        m = self._last_observed(observed_k, b, t)
        return self._prepare(tactile, (h // p_h, w // p_w), t, m, b)

    def _prepare(self, tactile, grid, t, last_observed, b) -> TactileState | None:
        if tactile is None:
            return None
        if isinstance(tactile, TactileState):
            got = (tactile.embedding.shape[0], tactile.embedding.shape[1], tuple(tactile.grid_hw))
            if got != (b, t, tuple(grid)) or tactile.last_observed is None \
                    or not torch.equal(tactile.last_observed, last_observed):
                raise ValueError(f"tactile state was prepared for (B, T, grid) = {got}, m = "
                                 f"{tactile.last_observed}; this call has {(b, t, tuple(grid))}, "
                                 f"m = {last_observed}")
            return tactile
        if tactile.batch_size != b:
            raise ValueError(f"tactile batch {tactile.batch_size} != video batch {b}")
        state = self.tactile.prepare(tactile, grid, t, last_observed)
        if state is not None:
            state.last_observed = last_observed
        return state

    # ------------------------------------------------------------ observed cache
    @staticmethod
    def _uniform(m: torch.Tensor) -> int:
        if bool((m != m[0]).any()):
            raise ValueError(f"the observed cache needs one K for the whole batch, got "
                             f"m = {m.tolist()}")
        return int(m[0])

    def encode_observed(self, hidden_states: torch.Tensor, encoder_hidden_states: torch.Tensor,
                        observed_k, tactile: TactileInputs | TactileState | None = None
                        ) -> ObservedCache:
        """Run the observed block (latents 0..m, timestep 0) once and keep each layer's keys
        and values. Only frames 0..m of ``hidden_states`` are read."""
        self._check_inputs(hidden_states, encoder_hidden_states)
        b, _, t, h, w = hidden_states.shape
        m = self._last_observed(observed_k, b, t)
        mi = self._uniform(m)
        _, p_h, p_w = self.transformer.config.patch_size
        grid = (h // p_h, w // p_w)
        frame_t = torch.zeros(b, t, device=m.device)
        chunks = latent_chunk_index(t, m, self.cfg.chunk_latents)
        state = self._prepare(tactile, grid, t, m, b)
        tokens, text = self._video_tokens(hidden_states, frame_t, chunks, encoder_hidden_states,
                                          0, mi + 1)
        tokens = self._append_extra(tokens, state, chunks, encoder_hidden_states,
                                    lambda f: f <= mi)
        plan = AttentionPlan.build(tokens.chunk, tokens.chunk)
        kv: dict[int, tuple[torch.Tensor, torch.Tensor]] = {}
        self._blocks(tokens, text, state, plan, mode="record", kv=kv)
        return ObservedCache(kv=kv, last_observed=mi, batch_size=b, grid_thw=(t, *grid),
                             num_tokens=tokens.hidden.shape[1])

    def _forward_cached(self, hidden_states, frame_t, text_raw, m, tactile,
                        cache: ObservedCache) -> torch.Tensor:
        b, _, t, h, w = hidden_states.shape
        mi = self._uniform(m)
        _, p_h, p_w = self.transformer.config.patch_size
        grid = (h // p_h, w // p_w)
        if (cache.last_observed, cache.batch_size, cache.grid_thw) != (mi, b, (t, *grid)):
            raise ValueError(
                f"observed cache was built for m={cache.last_observed}, B={cache.batch_size}, "
                f"grid {cache.grid_thw}; this call has m={mi}, B={b}, grid {(t, *grid)}")
        chunks = latent_chunk_index(t, m, self.cfg.chunk_latents)
        state = self._prepare(tactile, grid, t, m, b)
        tokens, text = self._video_tokens(hidden_states, frame_t, chunks, text_raw, mi + 1, t)
        tokens = self._append_extra(tokens, state, chunks, text_raw, lambda f: f > mi)
        cached_chunk = torch.zeros(b, cache.num_tokens, dtype=tokens.chunk.dtype,
                                   device=tokens.chunk.device)
        plan = AttentionPlan.build(tokens.chunk, torch.cat([cached_chunk, tokens.chunk], 1))
        hidden = self._blocks(tokens, text, state, plan, mode="cached", kv=cache.kv)
        n = tokens.num_video
        pred = self._head(hidden[:, :n], tokens.temb[:, :n], b, t - mi - 1, *grid)
        observed = pred.new_zeros(b, pred.shape[1], mi + 1, *pred.shape[3:])
        return torch.cat([observed, pred], dim=2)  # (B, z, T, H, W)


# ------------------------------------------------------------------------------ helpers
def zero_skeleton_channels(transformer: WanTransformer3DModel, cfg: ModelConfig) -> None:
    """Zero the patch-embedding weights of the hand-skeleton channels (the new ones), so the
    extended model equals the 2z + 4 channel model it extends."""
    with torch.no_grad():
        transformer.patch_embedding.weight[:, cfg.pretrained_in_channels:].zero_()


def _check_transformer(transformer: WanTransformer3DModel, cfg: ModelConfig) -> None:
    c = transformer.config
    want = cfg.diffusers_kwargs()
    for name in ("in_channels", "out_channels", "num_layers", "num_attention_heads",
                 "attention_head_dim", "ffn_dim", "text_dim", "freq_dim"):
        if c[name] != want[name]:
            raise ValueError(f"transformer {name} = {c[name]} but the model config asks for "
                             f"{want[name]}")
    if c.image_dim is not None or c.added_kv_proj_dim is not None:
        raise ValueError("DTWM uses the TI2V-style transformer without an image encoder")


def count_parameters(params) -> int:
    return sum(p.numel() for p in params)


__all__ = ["DTWMTransformer", "ObservedCache", "zero_skeleton_channels", "count_parameters"]

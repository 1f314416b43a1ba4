"""Building a model from a config and a checkpoint: the one assembly training and inference share.

``build_trainer`` (``dtwm_model.training.build``) and ``Predictor.from_checkpoint``
(``dtwm_model.inference.predictor``) both build the text encoder and the network here: the
tiny random UMT5 with a checkpoint's weights (umt5-xxl loads from its own folder), the backbone
(pretrained or random) with the config's LoRA, and a checkpoint's trained parameters on top.
Each caller keeps what differs: training fits or reads the codec and seeds the random weights,
inference moves the model to its device and dtype.
"""

from __future__ import annotations

from pathlib import Path

import torch

from dtwm_model import checkpoint as ckpt
from dtwm_model.network.loading import apply_lora, build_model, load_trainable_state_dict
from dtwm_model.network.pipeline_config import DTWMConfig
from dtwm_model.network.text import PromptEncoder, build_tiny_umt5

__all__ = ["build_network", "build_prompt_encoder", "load_trained"]


def build_prompt_encoder(cfg: DTWMConfig, source: str | Path | None, device: str | torch.device,
                         cache_dir: str | Path | None = None) -> PromptEncoder:
    """The prompt encoder of ``cfg.text``; the tiny encoder takes the weights of the checkpoint
    ``source`` when it has them (random ones otherwise, drawn from torch's global generator).
    A checkpoint's tiny encoder is built at the first prompt missing from the cache: a process
    whose prompts are all cached never imports transformers' UMT5 for it."""
    if cfg.text.kind != "tiny":
        return PromptEncoder(cfg.text, device=device, cache_dir=cache_dir)
    state = ckpt.read_text_state(source) if source is not None else None
    if state is None:
        return PromptEncoder(cfg.text, encoder=build_tiny_umt5(cfg.text), device=device,
                             cache_dir=cache_dir)

    def restored():  # from the weights read now (0.3 MB): the folder may be gone by the first miss
        encoder = build_tiny_umt5(cfg.text)
        encoder.load_state_dict(state)
        return encoder

    return PromptEncoder(cfg.text, device=device, cache_dir=cache_dir, encoder_factory=restored,
                         weights=state)


def build_network(cfg: DTWMConfig, pretrained: str | Path | None, dtype: torch.dtype):
    """The DTWM transformer of ``cfg.model`` on the backbone ``pretrained`` (None: random),
    with the config's LoRA applied."""
    model = build_model(cfg.model, pretrained=pretrained, dtype=dtype)
    apply_lora(model, cfg.model.lora)
    return model


def load_trained(model, path: str | Path, dtype: torch.dtype | None = None):
    """Load the checkpoint ``path``'s trained parameters into ``model`` (cast to ``dtype``
    when given); errors name the weights file. Returns ``model``."""
    path = Path(path)
    state = ckpt.read_trained_parameters(path)
    if dtype is not None:
        state = {k: v.to(dtype) for k, v in state.items()}
    load_trainable_state_dict(model, state, source=str(path / ckpt.WEIGHTS_FILE))
    return model

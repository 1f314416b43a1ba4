"""DTWM checkpoints: only what training changed, plus everything needed to rebuild the rest.

Layout of a checkpoint folder::

    config.json               DTWMConfig (model, codec, text, train, sampler, resolution)
    model.safetensors         trained parameters only (LoRA, patch embedding, tactile pathway;
                              the whole transformer for the dense tiny preset), by
                              ``DTWMTransformer.named_parameters()`` name
    channel_stats.json        the tactile channel statistics (``ChannelStats.save``)
    codec.safetensors         PCA codec buffers (tiny; the Wan VAE is loaded from its own file)
    text_encoder.safetensors  tiny random UMT5 weights (umt5-xxl is loaded from its folder)
    trainer_state.json        step, seconds, files (what wrote it)
    training_state/           optimizer.pt + lr_scheduler.pt (resume only; optional)

The frozen 5B backbone, the VAE and umt5-xxl never enter a checkpoint: they are rebuilt from
the user's local files named in ``config.json`` (or passed to ``Predictor.from_checkpoint``).
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import torch

from dtwm_data.channels import ChannelStats

from .pipeline_config import DTWMConfig

CONFIG_FILE = "config.json"
WEIGHTS_FILE = "model.safetensors"
STATS_FILE = "channel_stats.json"
CODEC_FILE = "codec.safetensors"
TEXT_FILE = "text_encoder.safetensors"
STATE_FILE = "trainer_state.json"
TRAINING_DIR = "training_state"
FORMAT = "dtwm_checkpoint"

__all__ = [
    "save_checkpoint",
    "read_config",
    "read_trained_parameters",
    "read_stats",
    "read_codec_state",
    "read_text_state",
    "load_training_state",
    "is_checkpoint",
    "CONFIG_FILE",
    "WEIGHTS_FILE",
]


def _save_tensors(tensors: dict[str, torch.Tensor], path: Path, metadata: dict | None = None) -> None:
    from safetensors.torch import save_file

    tmp = path.with_name(path.name + ".tmp")
    save_file({k: v.detach().cpu().contiguous() for k, v in tensors.items()}, str(tmp), metadata=metadata)
    os.replace(tmp, path)


def _load_tensors(path: Path) -> dict[str, torch.Tensor]:
    from safetensors.torch import load_file

    if not path.is_file():
        raise FileNotFoundError(f"checkpoint file missing: {path}")
    return load_file(str(path))


def save_checkpoint(path: str | Path, model, cfg: DTWMConfig, stats: ChannelStats | None = None,
                    codec=None, text=None, optimizer=None, lr_scheduler=None, step: int = 0,
                    seconds: float = 0.0, keep_training_dir: bool = False) -> Path:
    """Write a checkpoint folder (see the module docstring); returns its path.

    ``codec`` is saved only when it is a PCA codec, ``text`` (a PromptEncoder) only for the tiny
    encoder; ``optimizer``/``lr_scheduler`` go to ``training_state/`` for resuming.
    """
    from .codec import PCABlockCodec
    from .loading import trainable_state_dict

    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    cfg.to_json(path / CONFIG_FILE)
    _save_tensors(trainable_state_dict(model), path / WEIGHTS_FILE, {"format": FORMAT, "step": str(step)})
    files = [CONFIG_FILE, WEIGHTS_FILE]
    if stats is not None:
        stats.save(path / STATS_FILE)
        files.append(STATS_FILE)
    if isinstance(codec, PCABlockCodec):
        _save_tensors(codec.state_dict(), path / CODEC_FILE)
        files.append(CODEC_FILE)
    if text is not None and cfg.text.kind == "tiny":
        # clone: UMT5 ties shared.weight and encoder.embed_tokens.weight (safetensors refuses
        # shared storage); both load back into the one tied parameter
        _save_tensors({k: v.clone() for k, v in text.encoder.state_dict().items()}, path / TEXT_FILE)
        files.append(TEXT_FILE)
    if optimizer is not None:
        train_dir = path / TRAINING_DIR
        train_dir.mkdir(exist_ok=True)
        torch.save(optimizer.state_dict(), train_dir / "optimizer.pt")
        if lr_scheduler is not None:
            torch.save(lr_scheduler.state_dict(), train_dir / "lr_scheduler.pt")
    elif (path / TRAINING_DIR).exists() and not keep_training_dir:
        shutil.rmtree(path / TRAINING_DIR)  # stale state of an earlier save would mislead resume
    state = {"format": FORMAT, "step": int(step), "seconds": float(seconds), "files": files}
    (path / STATE_FILE).write_text(json.dumps(state, indent=2) + "\n")
    return path


def is_checkpoint(path: str | Path) -> bool:
    path = Path(path)
    return (path / CONFIG_FILE).is_file() and (path / WEIGHTS_FILE).is_file()


def _require(path: Path) -> Path:
    if not path.is_dir():
        raise FileNotFoundError(f"checkpoint folder not found: {path}")
    if not is_checkpoint(path):
        raise FileNotFoundError(f"{path} is not a DTWM checkpoint (needs {CONFIG_FILE} and {WEIGHTS_FILE})")
    return path


def read_config(path: str | Path) -> DTWMConfig:
    return DTWMConfig.from_json(_require(Path(path)) / CONFIG_FILE)


def read_trained_parameters(path: str | Path) -> dict[str, torch.Tensor]:
    return _load_tensors(_require(Path(path)) / WEIGHTS_FILE)


def read_stats(path: str | Path) -> ChannelStats:
    return ChannelStats.load(_require(Path(path)) / STATS_FILE)


def read_codec_state(path: str | Path) -> dict[str, torch.Tensor] | None:
    f = _require(Path(path)) / CODEC_FILE
    return _load_tensors(f) if f.is_file() else None


def read_text_state(path: str | Path) -> dict[str, torch.Tensor] | None:
    f = _require(Path(path)) / TEXT_FILE
    return _load_tensors(f) if f.is_file() else None


def read_trainer_state(path: str | Path) -> dict:
    f = _require(Path(path)) / STATE_FILE
    return json.loads(f.read_text()) if f.is_file() else {"step": 0}


def load_training_state(path: str | Path, optimizer=None, lr_scheduler=None) -> dict:
    """Restore optimizer / scheduler state (when saved) and return ``trainer_state.json``."""
    path = _require(Path(path))
    info = read_trainer_state(path)
    train_dir = path / TRAINING_DIR
    if optimizer is not None:
        f = train_dir / "optimizer.pt"
        if not f.is_file():
            raise FileNotFoundError(f"{f}: no optimizer state in this checkpoint; it cannot be resumed "
                                    f"(start a new run from it with --init instead)")
        optimizer.load_state_dict(torch.load(f, map_location="cpu", weights_only=True))
    if lr_scheduler is not None and (train_dir / "lr_scheduler.pt").is_file():
        lr_scheduler.load_state_dict(torch.load(train_dir / "lr_scheduler.pt", weights_only=False))
    return info

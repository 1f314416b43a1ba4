"""DTWM checkpoints: the one module that knows a checkpoint folder's layout.

Only what training changed is stored, plus everything needed to rebuild the rest::

    config.json               DTWMConfig (model, codec, text, train, sampler, resolution)
    model.safetensors         trained parameters only (LoRA, patch embedding, tactile pathway;
                              the whole transformer for the dense tiny preset), by
                              ``DTWMTransformer.named_parameters()`` name
    channel_stats.json        the tactile channel statistics (``ChannelStats.save``)
    codec.safetensors         PCA codec buffers (tiny; the Wan VAE is loaded from its own file)
    text_encoder.safetensors  tiny random UMT5 weights (umt5-xxl is loaded from its folder)
    trainer_state.json        step, seconds, files (what wrote it)
    training_state/           optimizer.pt + lr_scheduler.pt (resume only; optional)
    training_log.jsonl        one JSON line per logged step and held-out check (``Trainer``)
    release_predictor_chunk1.json, release_predictor_chunk2.json
                              the corpus's release predictors (``dtwm stats``), which the ROS
                              node's diagnostics load (optional; a missing one is reported)
    slip_warning.json, slip_warning_vision.json
                              the slip and release warning and its vision-only twin
                              (``dtwm_data.slip_fit``), which the ROS node's planner message and
                              diagnostics carry (optional; without them the warning is unknown)
    provenance.json           how the bundled default was made (``train_default``: command,
                              corpus, steps, seconds, the last held-out check, versions)
    motion.safetensors, motion.json
                              the motion layer (``dtwm_model.inference.motion``: hand head, camera
                              forecast; its config and fitting figures; optional, made by
                              ``dtwm train-motion``)
    motion_vision.safetensors, motion_vision.json
                              the motion layer's vision-only twin: its hand head without the glove,
                              what ``tactile_scale`` 0 predicts with (optional; fitted beside it)
    student.safetensors, student.json
                              a distilled few-step student (``dtwm distill``; optional)

``bundled_checkpoint()`` is the packaged default (``dtwm_model/default/``, every file above but
``training_state/``). Importing this module needs no torch: the node's parameter defaults
(``sampler_defaults``) and ``is_checkpoint`` are read without it; tensors are read and written
through safetensors / torch imported inside the functions that need them.

Loading never unpickles: tensors come from safetensors, ``training_state/*.pt`` through
``torch.load(weights_only=True)`` (plain containers of tensors and numbers; anything else --
a crafted file that would run code -- is refused with the file named). Every read error names
its file, and a ``config.json`` without the fields :func:`save_checkpoint` writes is refused
rather than completed from the full preset's defaults.

The frozen 5B backbone, the VAE and umt5-xxl never enter a checkpoint: they are rebuilt from
the user's local files named in ``config.json`` (or passed to ``Predictor.from_checkpoint``).
"""

from __future__ import annotations

import json
import os
import shutil
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # torch is imported inside the functions that need it
    import torch

from dtwm_data import keys
from dtwm_data.channels import ChannelStats
from dtwm_data.files import fsync_path as _fsync
from dtwm_model.network.pipeline_config import DistillConfig, DTWMConfig, SamplerConfig

# the safe tensor file helpers, re-exported: they live below the network (whose backbone
# loading reads safetensors too) so that the network never imports this module
from dtwm_model.network.tensor_files import read_safetensors, save_tensors  # noqa: F401

CONFIG_FILE = "config.json"
WEIGHTS_FILE = "model.safetensors"
STATS_FILE = keys.CHANNEL_STATS_FILE
CODEC_FILE = "codec.safetensors"
TEXT_FILE = "text_encoder.safetensors"
STATE_FILE = "trainer_state.json"
TRAINING_DIR = "training_state"
TRAINING_LOG_FILE = "training_log.jsonl"
RELEASE_PREDICTOR_FILES = keys.RELEASE_PREDICTOR_FILES
SLIP_WARNING_FILES = keys.SLIP_WARNING_FILES
PROVENANCE_FILE = "provenance.json"
MOTION_FILE = "motion.safetensors"
MOTION_CONFIG = "motion.json"
VISION_FILE = "motion_vision.safetensors"  # the motion layer's vision-only twin (tactile_scale 0)
VISION_CONFIG = "motion_vision.json"
STUDENT_FILE = "student.safetensors"
STUDENT_META = "student.json"
DISTILL_STATE_DIR = "distill_state"
FORMAT = "dtwm_checkpoint"

__all__ = [
    "bundled_checkpoint",
    "read_config_dict",
    "sampler_settings",
    "sampler_defaults",
    "save_checkpoint",
    "read_config",
    "read_trained_parameters",
    "read_stats",
    "read_codec_state",
    "read_text_state",
    "load_training_state",
    "read_safetensors",
    "read_state_file",
    "is_checkpoint",
    "copy_checkpoint",
    "CONFIG_FILE",
    "WEIGHTS_FILE",
]


def bundled_checkpoint() -> Path:
    """The bundled tiny checkpoint folder (``dtwm_model/default/``)."""
    return Path(str(resources.files("dtwm_model") / "default"))



def _staging(path: Path) -> Path:
    """The folder a save of ``path`` is written into first (same filesystem: renames are atomic)."""
    return path.with_name(f".{path.name}.partial")


def _commit(stage: Path, path: Path, drop: tuple[str, ...] = ()) -> None:
    """Move the staged checkpoint ``stage`` into ``path``. A new ``path`` is one atomic rename;
    an existing one (a run folder, which also holds checkpoints/ and the log) has its
    ``trainer_state.json`` removed first and written last, so a kill in between leaves a folder
    that says it is incomplete rather than one mixing two saves. Renames need no disk space:
    a full disk fails in the staging, with ``path`` untouched. ``drop``: entries of an existing
    ``path`` the new save has not and must not keep."""
    for f in stage.rglob("*"):
        if f.is_file():
            _fsync(f)
    _fsync(stage)
    if not path.exists():
        os.rename(stage, path)
        _fsync(path.parent)
        return
    (path / STATE_FILE).unlink(missing_ok=True)
    _fsync(path)
    for name in drop:
        if (path / name).is_dir() and not (stage / name).exists():
            shutil.rmtree(path / name)
    for f in sorted(stage.iterdir(), key=lambda f: f.name == STATE_FILE):  # the state last
        if f.is_dir() and (path / f.name).is_dir():
            shutil.rmtree(path / f.name)
        os.replace(f, path / f.name)
    _fsync(path)
    stage.rmdir()


def read_state_file(path: str | Path) -> dict:
    """A ``torch.save``-d state dict, loaded with ``weights_only=True`` (no code runs).

    Raises:
        ValueError: ``path`` is unreadable or holds anything but tensors, numbers, strings and
            plain containers (e.g. a pickle payload), named.
    """
    import pickle

    import torch

    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError, OSError, ValueError) as exc:
        raise ValueError(f"{path}: refused, not a plain state dict (loaded with weights_only=True, "
                         f"so a file holding code cannot run it): {exc}") from exc


def save_checkpoint(path: str | Path, model, cfg: DTWMConfig, stats: ChannelStats | None = None,
                    codec=None, text=None, optimizer=None, lr_scheduler=None, step: int = 0,
                    seconds: float = 0.0, keep_training_dir: bool = False) -> Path:
    """Write a checkpoint folder (see the module docstring); returns its path.

    ``codec`` is saved only when it is a PCA codec, ``text`` (a PromptEncoder) only for the tiny
    encoder; ``optimizer``/``lr_scheduler`` go to ``training_state/`` for resuming.

    The save is atomic (``_commit``): files are written and fsynced in a staging folder beside
    ``path``, then renamed in; a save that is killed or fails (a full disk) leaves the previous
    checkpoint at ``path`` as it was, and an OSError names the checkpoint.
    """
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    path = _staging(final)
    shutil.rmtree(path, ignore_errors=True)  # a save that was killed
    path.mkdir()
    try:
        files = _write_checkpoint_files(path, model, cfg, stats, codec, text, optimizer,
                                        lr_scheduler, step)
        state = {"format": FORMAT, "step": int(step), "seconds": float(seconds), "files": files}
        (path / STATE_FILE).write_text(json.dumps(state, indent=2) + "\n")
        # stale training state of an earlier save would mislead resume
        _commit(path, final, drop=(TRAINING_DIR,) if optimizer is None and not keep_training_dir
                else ())
    except OSError as exc:
        shutil.rmtree(path, ignore_errors=True)
        raise OSError(exc.errno, f"cannot save the checkpoint {final} (nothing of this save "
                      f"kept): {exc.strerror or exc}", exc.filename) from exc
    except BaseException:
        shutil.rmtree(path, ignore_errors=True)
        raise
    return final


def _write_checkpoint_files(path: Path, model, cfg, stats, codec, text, optimizer,
                            lr_scheduler, step: int) -> list[str]:
    """Write the checkpoint's files into the (staging) folder ``path``; returns their names."""
    import torch

    from dtwm_model.network.codec import PCABlockCodec
    from dtwm_model.network.loading import trainable_state_dict

    cfg.to_json(path / CONFIG_FILE)
    save_tensors(trainable_state_dict(model), path / WEIGHTS_FILE, {"format": FORMAT, "step": str(step)})
    files = [CONFIG_FILE, WEIGHTS_FILE]
    if stats is not None:
        stats.save(path / STATS_FILE)
        files.append(STATS_FILE)
    if isinstance(codec, PCABlockCodec):
        save_tensors(codec.state_dict(), path / CODEC_FILE)
        files.append(CODEC_FILE)
    if text is not None and cfg.text.kind == "tiny":
        # clone: UMT5 ties shared.weight and encoder.embed_tokens.weight (safetensors refuses
        # shared storage); both load back into the one tied parameter
        save_tensors({k: v.clone() for k, v in text.encoder.state_dict().items()}, path / TEXT_FILE)
        files.append(TEXT_FILE)
    if optimizer is not None:
        train_dir = path / TRAINING_DIR
        train_dir.mkdir(exist_ok=True)
        torch.save(optimizer.state_dict(), train_dir / "optimizer.pt")
        if lr_scheduler is not None:
            torch.save(lr_scheduler.state_dict(), train_dir / "lr_scheduler.pt")
    return files


def copy_checkpoint(src: str | Path, out: str | Path) -> None:
    """Copy the checkpoint ``src`` into ``out`` (its training state excepted) unless ``out``
    already is a checkpoint (``dtwm distill``: the student goes beside the teacher)."""
    src, out = Path(src), Path(out)
    if is_checkpoint(out):
        return
    out.mkdir(parents=True, exist_ok=True)
    for f in src.iterdir():
        if f.is_file():
            shutil.copy2(f, out / f.name)
        elif f.name != TRAINING_DIR:
            shutil.copytree(f, out / f.name, dirs_exist_ok=True)


def is_checkpoint(path: str | Path) -> bool:
    path = Path(path)
    return (path / CONFIG_FILE).is_file() and (path / WEIGHTS_FILE).is_file()


def _require(path: Path) -> Path:
    if not path.is_dir():
        raise FileNotFoundError(f"checkpoint folder not found: {path}")
    if not is_checkpoint(path):
        raise FileNotFoundError(f"{path} is not a DTWM checkpoint (needs {CONFIG_FILE} and {WEIGHTS_FILE})")
    return path


CONFIG_FIELDS = ("name", "model", "codec", "text", "train", "sampler", "height", "width")
"""The top-level fields of a checkpoint's ``config.json`` (``DTWMConfig.to_dict``)."""


def read_config_dict(path: str | Path) -> dict[str, Any]:
    """The checkpoint's ``config.json`` as plain JSON (no config classes, no torch). One
    lacking any of ``CONFIG_FIELDS`` is refused (an empty one would otherwise become the full
    preset). Errors name the file."""
    f = _require(Path(path)) / CONFIG_FILE
    try:
        data = json.loads(f.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{f}: not readable JSON ({exc})") from exc
    if not isinstance(data, dict):
        raise ValueError(f"{f}: expected a JSON object, got {type(data).__name__}")
    missing = [k for k in CONFIG_FIELDS if k not in data]
    if missing:
        raise ValueError(f"{f}: field(s) {missing} missing; a checkpoint's config.json is "
                         f"written whole by save_checkpoint (refusing to fill it in from a preset)")
    return data


def read_config(path: str | Path) -> DTWMConfig:
    """The checkpoint's DTWMConfig (``read_config_dict``, then validated field by field)."""
    data = read_config_dict(path)
    try:
        return DTWMConfig.from_dict(data)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{Path(path) / CONFIG_FILE}: {exc}") from exc


def sampler_settings(config: dict[str, Any]) -> dict[str, Any]:
    """How a checkpoint asks to be sampled, from its ``config.json`` dict: steps, guidance and
    the tactile footprint width and lambda in use at inference
    (``SamplerConfig.inference_settings``). Raises KeyError / TypeError / ValueError on a
    malformed dict."""
    tactile = config["model"]["tactile"]
    return SamplerConfig.from_dict(config["sampler"]).inference_settings(tactile["sigma_eval"],
                                                                         tactile["scale"])


def sampler_defaults(path: str | Path | None = None) -> dict[str, Any]:
    """``sampler_settings`` of the checkpoint at ``path`` (None = the bundled one). Raises
    FileNotFoundError / ValueError naming the file when it cannot be read."""
    folder = bundled_checkpoint() if path is None else Path(path)
    config = read_config_dict(folder)
    try:
        return sampler_settings(config)
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{folder / CONFIG_FILE}: no sampler settings ({exc!r})") from exc


def read_trained_parameters(path: str | Path) -> dict[str, torch.Tensor]:
    return read_safetensors(_require(Path(path)) / WEIGHTS_FILE)


def read_stats(path: str | Path) -> ChannelStats:
    return ChannelStats.load(_require(Path(path)) / STATS_FILE)


def read_codec_state(path: str | Path) -> dict[str, torch.Tensor] | None:
    f = _require(Path(path)) / CODEC_FILE
    return read_safetensors(f) if f.is_file() else None


def read_text_state(path: str | Path) -> dict[str, torch.Tensor] | None:
    f = _require(Path(path)) / TEXT_FILE
    return read_safetensors(f) if f.is_file() else None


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
        optimizer.load_state_dict(read_state_file(f))
    if lr_scheduler is not None and (train_dir / "lr_scheduler.pt").is_file():
        lr_scheduler.load_state_dict(read_state_file(train_dir / "lr_scheduler.pt"))
    return info


def has_student(path: str | Path) -> bool:
    return (Path(path) / STUDENT_FILE).is_file()


def read_student(path: str | Path) -> tuple[dict[str, torch.Tensor], dict]:
    """(trained parameters, metadata) of a checkpoint's student; errors name the file."""
    path = Path(path)
    weights = read_safetensors(path / STUDENT_FILE)
    meta_path = path / STUDENT_META
    try:
        meta = json.loads(meta_path.read_text())
        DistillConfig.from_dict(meta["config"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"{meta_path}: unreadable student metadata ({exc})") from exc
    return weights, meta

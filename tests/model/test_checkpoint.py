"""Checkpoint layout: only trained parameters, config + stats + codec + tiny text encoder."""

from __future__ import annotations

import dataclasses

import pytest
import torch
from pipeline_factory import tiny_pipeline
from safetensors.torch import load_file

from dtwm_model import checkpoint as ckpt
from dtwm_model.network.config import LoRAConfig
from dtwm_model.network.loading import apply_lora, build_model, trainable_state_dict


def test_tiny_checkpoint_round_trip(tmp_path):
    cfg, model, codec, text, stats = tiny_pipeline()
    ckpt.save_checkpoint(tmp_path, model, cfg, stats=stats, codec=codec, text=text, step=7)
    for f in (ckpt.CONFIG_FILE, ckpt.WEIGHTS_FILE, ckpt.STATS_FILE, ckpt.CODEC_FILE, ckpt.TEXT_FILE):
        assert (tmp_path / f).is_file(), f
    assert ckpt.read_config(tmp_path) == cfg
    trained = ckpt.read_trained_parameters(tmp_path)
    for k, v in trainable_state_dict(model).items():
        torch.testing.assert_close(trained[k], v, rtol=0, atol=0)
    assert ckpt.read_trainer_state(tmp_path)["step"] == 7
    codec_state = ckpt.read_codec_state(tmp_path)
    assert torch.equal(codec_state["group_basis"], codec.group_basis)
    s = ckpt.read_stats(tmp_path)
    assert (s.mean["left"] == stats.mean["left"]).all()
    text_state = ckpt.read_text_state(tmp_path)
    assert torch.equal(text_state["shared.weight"], text.encoder.state_dict()["shared.weight"])


def test_lora_checkpoint_holds_only_trained_parameters(tmp_path):
    cfg, _, codec, text, stats = tiny_pipeline()
    cfg.model = dataclasses.replace(cfg.model, lora=LoRAConfig(rank=4, alpha=4.0))
    model = apply_lora(build_model(cfg.model))
    ckpt.save_checkpoint(tmp_path, model, cfg, stats=stats)
    keys = set(load_file(str(tmp_path / ckpt.WEIGHTS_FILE)))
    assert keys == set(trainable_state_dict(model))
    assert all("lora_" in k or ".patch_embedding." in k or k.startswith("tactile.") for k in keys)
    frozen = sum(p.numel() for p in model.parameters() if not p.requires_grad)
    saved = sum(v.numel() for v in load_file(str(tmp_path / ckpt.WEIGHTS_FILE)).values())
    assert saved == sum(p.numel() for p in model.parameters() if p.requires_grad)
    assert 0 < saved < frozen  # the frozen backbone stays out


def test_missing_checkpoint_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="not found"):
        ckpt.read_config(tmp_path / "nothing")
    (tmp_path / "half").mkdir()
    (tmp_path / "half" / ckpt.CONFIG_FILE).write_text("{}")
    with pytest.raises(FileNotFoundError, match="model.safetensors"):
        ckpt.read_trained_parameters(tmp_path / "half")


# ------------------------------------------------------------------------- faults (#14)
class _Payload:
    """Unpickling this runs ``marker.touch()``: what a crafted ``.pt`` file could do."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        import pathlib

        return (pathlib.Path.touch, (pathlib.Path(self.marker),))


def test_pickle_payload_in_training_state_is_refused(tmp_path):
    cfg, model, _, _, stats = tiny_pipeline()
    opt = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad], lr=1e-3)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda step: 1.0)
    ckpt.save_checkpoint(tmp_path, model, cfg, stats=stats, optimizer=opt, lr_scheduler=sched)
    ckpt.load_training_state(tmp_path, opt, sched)  # the real files load with weights_only
    marker = tmp_path / "pwned"
    torch.save({"last_epoch": _Payload(marker)}, tmp_path / ckpt.TRAINING_DIR / "lr_scheduler.pt")
    with pytest.raises(ValueError, match=r"lr_scheduler\.pt: refused"):
        ckpt.load_training_state(tmp_path, opt, sched)
    assert not marker.exists()


def test_truncated_weights_and_empty_config_name_the_file(tmp_path):
    cfg, model, codec, text, stats = tiny_pipeline()
    ckpt.save_checkpoint(tmp_path, model, cfg, stats=stats, codec=codec, text=text)
    weights = tmp_path / ckpt.WEIGHTS_FILE
    weights.write_bytes(weights.read_bytes()[:100])
    with pytest.raises(ValueError, match=rf"{weights}: not a readable safetensors file"):
        ckpt.read_trained_parameters(tmp_path)
    (tmp_path / ckpt.CONFIG_FILE).write_text("{}")
    with pytest.raises(ValueError, match=r"config\.json: field\(s\) \['name', 'model'"):
        ckpt.read_config(tmp_path)


def test_the_layout_names_every_file_of_the_bundled_checkpoint():
    """The module docstring is the layout: every file the bundled default carries is in it."""
    folder = ckpt.bundled_checkpoint()
    files = sorted(p.name for p in folder.iterdir() if not p.name.startswith("."))
    assert ckpt.CONFIG_FILE in files and ckpt.WEIGHTS_FILE in files
    missing = [f for f in files if f not in ckpt.__doc__]
    assert not missing, f"checkpoint layout docstring omits {missing}"


def test_the_bundled_config_round_trips_unchanged():
    """Every field name and JSON key of an existing checkpoint survives load + save."""
    import json

    def kept(old, new, where="config"):  # every key of ``old`` in ``new`` with its value
        if isinstance(old, dict):
            assert isinstance(new, dict), where
            for k, v in old.items():
                assert k in new, f"{where}.{k} lost"
                kept(v, new[k], f"{where}.{k}")
        else:
            assert old == new, where

    raw = json.loads((ckpt.bundled_checkpoint() / ckpt.CONFIG_FILE).read_text())
    kept(raw, ckpt.read_config(ckpt.bundled_checkpoint()).to_dict())
    assert ckpt.read_config_dict(ckpt.bundled_checkpoint()) == raw


def test_copy_checkpoint_copies_all_but_the_training_state_and_never_overwrites(tmp_path):
    src = tmp_path / "src"
    cfg, model, codec, text, stats = tiny_pipeline()
    ckpt.save_checkpoint(src, model, cfg, stats=stats, codec=codec, text=text)
    (src / ckpt.TRAINING_DIR).mkdir(exist_ok=True)
    (src / ckpt.TRAINING_DIR / "optimizer.pt").write_bytes(b"x")
    (src / "extra").mkdir()
    (src / "extra" / "note.txt").write_text("kept")
    out = tmp_path / "out"
    ckpt.copy_checkpoint(src, out)
    assert ckpt.is_checkpoint(out) and not (out / ckpt.TRAINING_DIR).exists()
    assert (out / "extra" / "note.txt").read_text() == "kept"
    assert (out / ckpt.WEIGHTS_FILE).read_bytes() == (src / ckpt.WEIGHTS_FILE).read_bytes()
    (out / ckpt.WEIGHTS_FILE).write_bytes(b"student run")  # out is a checkpoint now: left alone
    ckpt.copy_checkpoint(src, out)
    assert (out / ckpt.WEIGHTS_FILE).read_bytes() == b"student run"


def test_the_bundled_checkpoint_copies_into_a_new_folder(tmp_path):
    """What ``dtwm distill`` without --checkpoint starts from."""
    ckpt.copy_checkpoint(ckpt.bundled_checkpoint(), tmp_path / "d")
    assert ckpt.read_config(tmp_path / "d") == ckpt.read_config(ckpt.bundled_checkpoint())

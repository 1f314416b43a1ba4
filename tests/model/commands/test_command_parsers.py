"""The model commands' own entry points and the backbone options that train, predict and eval
share: each parser builds, and the Wan2.2 paths reach ``Predictor.from_checkpoint``'s keywords."""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path

import pytest

from dtwm_model.commands.backbone_args import backbone_paths

TRIO = ["--transformer", "wan/", "--vae", "Wan2.2_VAE.pth", "--text-encoder", "umt5-xxl/"]
REQUIRED = {
    "dtwm_model.commands.train": ["--clips", "c", "--out", "o"],
    "dtwm_model.commands.predict": ["--clips", "c", "--out", "o"],
    "dtwm_eval.commands.eval": ["--checkpoint", "default", "--clips", "c", "--split", "s", "--out", "o"],
}


@pytest.mark.parametrize("module", sorted(REQUIRED))
def test_backbone_options_parse_in_every_command(module):
    parser = argparse.ArgumentParser()
    importlib.import_module(module).configure_parser(parser)
    assert backbone_paths(parser.parse_args(REQUIRED[module] + TRIO)) == {
        "transformer_path": Path("wan/"), "vae_path": Path("Wan2.2_VAE.pth"),
        "text_encoder_path": Path("umt5-xxl/")}
    assert set(backbone_paths(parser.parse_args(REQUIRED[module])).values()) == {None}


@pytest.mark.parametrize("module, prog", [("dtwm_model.commands.train", "dtwm train"),
                                          ("dtwm_model.commands.distill", "dtwm distill"),
                                          ("dtwm_model.commands.train_motion", "dtwm train-motion")])
def test_standalone_entry_points_build_their_parser(module, prog, capsys):
    with pytest.raises(SystemExit) as stop:
        importlib.import_module(module).main(["--help"])
    assert stop.value.code == 0 and capsys.readouterr().out.startswith(f"usage: {prog}")

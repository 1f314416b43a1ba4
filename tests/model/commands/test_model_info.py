"""``dtwm model-info``: the paper's counts at full size on the meta device."""

from __future__ import annotations

import argparse
import json

import pytest

from dtwm_model.commands import model_info as cmd
from dtwm_model.network.config import ModelConfig
from dtwm_model.network.loading import model_info


@pytest.fixture(scope="module")
def full():
    return model_info("full", "meta")


def test_full_size_counts_are_the_papers(full):
    c = full["counts"]
    assert c["transformer"] == 5_001_016_512
    assert c["patch_embedding"] == 1_821_696
    assert c["injector"] == 47_232_000
    assert c["lora"] == 164_261_888 and c["lora_modules"] == 306
    # ours, (138 + 147 + 49 + 2 + 2) x 3072; the paper's 4,349,725 is under-specified
    assert c["tactile_embedding"] == 338 * 3072
    assert c["trainable"] == c["lora"] + c["patch_embedding"] + c["tactile_embedding"] + \
        c["injector"]
    assert full["paper"]["tactile_embedding"] == 4_349_725


def _cli(argv, capsys):
    parser = argparse.ArgumentParser()
    cmd.configure_parser(parser)
    rc = cmd.run(parser.parse_args(argv))
    return rc, capsys.readouterr()


def test_cli_tiny_on_cpu_prints_json(capsys, tmp_path):
    rc, out = _cli(["--config", "tiny", "--device", "cpu"], capsys)
    assert rc == 0
    doc = json.loads(out.out)
    c = doc["counts"]
    assert doc["config"] == "tiny" and c["lora"] == 0
    assert c["trainable"] == doc["total"]  # rank 0: everything trains
    path = tmp_path / "m.json"
    ModelConfig.preset("tiny").to_json(path)
    rc, out2 = _cli(["--config", str(path), "--variant", "control"], capsys)
    assert rc == 0
    doc2 = json.loads(out2.out)
    assert doc2["variant"] == "control" and doc2["counts"] == c  # same capacity as DTWM


def test_cli_bad_config_fails_cleanly(capsys):
    rc, out = _cli(["--config", "no-such-preset"], capsys)
    assert rc == 2 and "no-such-preset" in out.err

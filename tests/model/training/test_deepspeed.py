"""The shipped DeepSpeed ZeRO-2 config through DeepSpeed's own validation, and a ZeRO-2 step of
the tiny DTWM on CPU (gloo). DeepSpeed is optional (``requirements-deepspeed.txt``): without it
these tests skip with that reason."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from ports import free_port

deepspeed = pytest.importorskip(
    "deepspeed", reason="DeepSpeed is not installed (optional: pip install -r requirements-deepspeed.txt)")

CONFIG = Path(__file__).resolve().parents[3] / "config" / "deepspeed_zero2_offload.json"
WORKER = Path(__file__).with_name("deepspeed_worker.py")


def test_shipped_zero2_config_passes_deepspeeds_validation():
    from deepspeed.runtime.config import DeepSpeedConfig

    from dtwm_model.network.pipeline_config import TrainConfig

    doc = json.loads(CONFIG.read_text())
    cfg = DeepSpeedConfig(doc)
    assert cfg.zero_optimization_stage == 2 and cfg.zero_config.offload_optimizer.device == "cpu"
    assert cfg.gradient_clipping == TrainConfig().max_grad_norm  # the trainer's clip, 1.0
    assert cfg.bfloat16_config.enabled and cfg.train_micro_batch_size_per_gpu == 1
    typo = {**doc, "zero_optimization": {**doc["zero_optimization"], "offload_optimizr": {"device": "cpu"}}}
    with pytest.raises(ValueError, match="offload_optimizr"):  # the validation does reject a bad key
        DeepSpeedConfig(typo)


def _cpu_adam_built() -> bool:
    from torch.utils.cpp_extension import _get_build_directory

    return any(Path(_get_build_directory("cpu_adam", False)).glob("cpu_adam*.so"))


def _step(tmp_path, offload: str) -> dict:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MASTER_PORT": str(free_port()), "DS_ACCELERATOR": "cpu"}
    out = tmp_path / "step.json"
    proc = subprocess.run([sys.executable, str(WORKER), str(CONFIG), offload, str(out)], env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return json.loads(out.read_text())


@pytest.mark.slow
def test_zero2_step_on_cpu(tmp_path):
    r = _step(tmp_path, "none")
    assert r["zero_stage"] == 2 and r["optimizer"] == "DeepSpeedZeroOptimizer" and r["base_optimizer"] == "AdamW"
    assert r["tensors_moved"] > 0 and r["clip"] == 1.0 and r["loss"] == r["loss"]


@pytest.mark.slow
@pytest.mark.skipif(not _cpu_adam_built(), reason="DeepSpeed's CPU Adam op is not built here (its JIT "
                    "build takes minutes): python -c 'from deepspeed.ops.op_builder import CPUAdamBuilder; "
                    "CPUAdamBuilder().load()'")
def test_zero2_offload_step_on_cpu(tmp_path):
    r = _step(tmp_path, "cpu")
    assert r["zero_stage"] == 2 and r["base_optimizer"] == "DeepSpeedCPUAdam" and r["tensors_moved"] > 0

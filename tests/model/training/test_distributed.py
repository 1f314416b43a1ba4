"""Training under ``accelerate launch --multi_gpu --num_processes 2`` on CPU (gloo): disjoint data per process,
averaged gradients, one checkpoint written by the main process and resumed by both.

The processes run ``distributed_worker.py`` (the real ``dtwm train`` code path) on a 3-clip
synthetic clip cache with a one-block tiny config, so the launch takes seconds of CPU.
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from ports import free_port

pytestmark = pytest.mark.slow

WORKER = Path(__file__).with_name("distributed_worker.py")


def micro_config(path: Path) -> Path:
    from dtwm_model.network.pipeline_config import DTWMConfig

    cfg = DTWMConfig.tiny()
    tr = dataclasses.replace(cfg.model.transformer, num_layers=1)
    cfg = dataclasses.replace(
        # the frame-K anchor: the machinery under test needs no motion layer fitted first
        cfg, model=dataclasses.replace(cfg.model, transformer=tr, anchor="held", tactile=dataclasses.replace(
            cfg.model.tactile, injection_blocks=(0,))),
        codec=dataclasses.replace(cfg.codec, fit_max_clips=3),
        train=dataclasses.replace(cfg.train, batch_size=2, log_every=1, save_every=100))
    path.write_text(cfg.to_json())
    return path


@pytest.fixture(scope="module")
def launched(tmp_path_factory):
    from dtwm_data.clips import build_clip_cache
    from dtwm_data.synth import SynthConfig, synthesize_corpus

    root = tmp_path_factory.mktemp("distributed")
    synthesize_corpus(root / "corpus", config=SynthConfig(episodes=1, frames=(150, 150)))
    build_clip_cache(root / "corpus", root / "clips", progress=False)
    config = micro_config(root / "micro.json")
    # accelerate 1.15's --cpu runs one process (its multi-CPU launcher is mpirun with a
    # hostfile); --multi_gpu is its torchrun launcher, and on a machine without CUDA the
    # processes' Accelerator(cpu=True) joins them over gloo
    cmd = [sys.executable, "-m", "accelerate.commands.launch", "--multi_gpu", "--num_processes", "2",
           "--num_machines", "1", "--mixed_precision", "no", "--dynamo_backend", "no",
           "--main_process_port", str(free_port()), str(WORKER), str(root / "clips"), str(config),
           str(root / "out")]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "TOKENIZERS_PARALLELISM": "false"}
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=420, env=env)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    ranks = [json.loads((root / "out" / f"rank{i}.json").read_text()) for i in range(2)]
    return root / "out", ranks


def test_two_processes_draw_from_disjoint_shares(launched):
    _, (r0, r1) = launched
    assert r0["world"] == r1["world"] == 2
    assert not set(r0["share"]) & set(r1["share"]) and len(r0["share"]) + len(r1["share"]) == 3
    assert set(r0["clip_ids"]) <= set(r0["share"]) and set(r1["clip_ids"]) <= set(r1["share"])
    assert r0["own_grads_differ"] > 1e-3 * r0["grad_scale"]  # the processes' own gradients differ


def test_gradients_are_averaged_and_parameters_stay_equal(launched):
    _, ranks = launched
    for r in ranks:
        assert r["synced_minus_mean_own"] <= 1e-5 * r["grad_scale"], r
        assert r["synced_across_ranks"] == 0.0 and r["params_across_ranks"] == 0.0, r


def test_checkpoint_written_once_and_resumed(launched):
    from dtwm_model.checkpoint import read_trainer_state
    from dtwm_model.network.pipeline_config import DTWMConfig

    out, _ = launched
    assert read_trainer_state(out / "run")["step"] == 3
    log = [json.loads(x) for x in (out / "run" / "training_log.jsonl").read_text().splitlines()]
    steps = [r for r in log if "loss" in r]
    assert [r["step"] for r in steps] == [1, 2, 3]  # one writer; the resumed run continued at 3
    # the schedule counts optimizer steps, not steps x processes
    tc = DTWMConfig.tiny().train
    assert [r["lr"] for r in steps] == pytest.approx([tc.learning_rate * s / tc.warmup_steps for s in (1, 2, 3)])


def test_a_deepspeed_launch_on_cpu_says_it_trains_without_zero(tmp_path, monkeypatch):
    import dataclasses as dc

    # accelerate refuses ACCELERATE_USE_DEEPSPEED without the package (requirements-deepspeed.txt)
    pytest.importorskip("deepspeed", reason="deepspeed is optional: pip install -r requirements-deepspeed.txt")

    from pipeline_factory import FakeStore, make_sample, tiny_pipeline

    from dtwm_model.network.inputs import InputBuilder
    from dtwm_model.training.trainer import Trainer

    monkeypatch.setenv("ACCELERATE_USE_DEEPSPEED", "true")
    samples = [make_sample(0)]
    cfg, model, codec, text, stats = tiny_pipeline(samples=samples)
    cfg.train = dc.replace(cfg.train, batch_size=1)
    builder = InputBuilder(codec, stats, (cfg.height, cfg.width), pathway=model.tactile)
    store = FakeStore(samples)
    with pytest.warns(UserWarning, match="without ZeRO"):
        trainer = Trainer(cfg, model, builder, text, store, store.clip_ids, tmp_path, stats=stats)
    assert not trainer.deepspeed

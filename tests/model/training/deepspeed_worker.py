"""One DeepSpeed ZeRO-2 step of the tiny DTWM on CPU (gloo), for ``test_deepspeed.py`` (not a test).

    python tests/model/training/deepspeed_worker.py CONFIG_JSON OFFLOAD(cpu|none) OUT_JSON

The shipped ZeRO-2 config with the optimizer offload set to OFFLOAD; the optimizer is the
trainer's own (``make_optimizer``: DeepSpeed's CPU AdamW when offloaded), the loss the
flow-matching objective on one training clip. Writes what the step did to OUT_JSON.
"""

from __future__ import annotations

import json
import os
import sys

import torch

# run as a script: the model tests' factory is one folder up
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from pipeline_factory import make_sample, tiny_pipeline


def main(config: str, offload: str, out: str) -> int:
    import deepspeed

    from dtwm_model.network.inputs import InputBuilder
    from dtwm_model.network.loading import trainable_parameter_groups
    from dtwm_model.training.trainer import FlowMatchingObjective, make_optimizer

    for k, v in {"MASTER_ADDR": "127.0.0.1", "RANK": "0", "WORLD_SIZE": "1", "LOCAL_RANK": "0"}.items():
        os.environ.setdefault(k, v)
    deepspeed.init_distributed(dist_backend="gloo")
    doc = json.loads(open(config).read())
    doc["zero_optimization"]["offload_optimizer"] = {"device": offload}
    cfg, model, codec, text, stats = tiny_pipeline()
    builder = InputBuilder(codec, stats, (cfg.height, cfg.width), pathway=model.tactile)
    optimizer = make_optimizer(trainable_parameter_groups(model), cfg.train, cpu_offload=offload == "cpu")
    engine, optimizer, _, _ = deepspeed.initialize(model=model, optimizer=optimizer, config=doc)
    batch = builder.training_inputs(builder.encode_clip(make_sample(0)), 12)
    batch = batch.to(device=engine.device, dtype=torch.bfloat16)
    emb = text(batch.prompts).to(torch.bfloat16)
    before = [p.detach().float().clone() for p in engine.module.parameters()]
    loss, _ = FlowMatchingObjective(cfg.train, prediction=cfg.model.prediction)(
        engine, batch, emb, torch.Generator().manual_seed(0))
    engine.backward(loss)
    engine.step()
    moved = sum(int(not torch.equal(a, p.detach().float())) for a, p in zip(before, engine.module.parameters()))
    report = {"zero_stage": engine.zero_optimization_stage(), "optimizer": type(engine.optimizer).__name__,
              "base_optimizer": type(optimizer.optimizer if hasattr(optimizer, "optimizer") else optimizer).__name__,
              "loss": float(loss), "tensors_moved": moved, "tensors": len(before),
              "clip": engine.gradient_clipping(), "offload": offload}
    open(out, "w").write(json.dumps(report) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:4]))

"""Run by ``accelerate launch --multi_gpu --num_processes 2`` on CPU from ``test_distributed.py`` (not a test).

    accelerate launch --multi_gpu --num_processes 2 tests/model/training/distributed_worker.py CLIPS CONFIG OUT

On every process: (1) one step's gradients computed twice from the same draws, first without
the all-reduce (``no_sync``: this process's own gradient), then with it; the averaged gradient
must be the mean of the processes' own ones, equal on every process, and the updated parameters
equal; (2) ``dtwm train`` (its ``main``) for 2 steps, then resumed from that checkpoint to 3.
Each process writes ``OUT/rank<i>.json`` with its clip ids and the differences measured.
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
from pathlib import Path

import torch

from dtwm_model.commands import train as train_cmd
from dtwm_model.training.build import TrainOptions, build_trainer


def _flat(tensors) -> torch.Tensor:
    return torch.cat([t.detach().reshape(-1).float() for t in tensors])


def gradient_check(clips: Path, config: Path, out: Path) -> dict:
    parser = argparse.ArgumentParser()
    train_cmd.configure_parser(parser)
    args = parser.parse_args(["--clips", str(clips), "--config", str(config), "--split", "all",
                              "--out", str(out / "grad_run"), "--no-progress"])
    trainer = build_trainer(TrainOptions.from_namespace(args))
    acc, params = trainer.accelerator, trainer._trained()
    streams = copy.deepcopy(trainer.rng), trainer.generator.get_state()
    with acc.no_sync(trainer.model):
        trainer.compute_gradients()
    own = _flat(p.grad for p in params)
    ids = list(trainer.last_batch_ids)
    trainer.optimizer.zero_grad(set_to_none=True)
    trainer.rng, _ = copy.deepcopy(streams[0]), trainer.generator.set_state(streams[1])
    trainer.compute_gradients()
    assert trainer.last_batch_ids == ids, "the replayed draws differ"
    synced = _flat(p.grad for p in params)
    every_own, every_synced = acc.gather(own[None]), acc.gather(synced[None])
    trainer.apply_update()
    every_param = acc.gather(_flat(params)[None])
    return {
        "rank": acc.process_index, "world": acc.num_processes, "clip_ids": ids,
        "share": trainer.rank_clip_ids,
        "own_grads_differ": (every_own[0] - every_own[-1]).abs().max().item(),
        "synced_minus_mean_own": (synced - every_own.mean(0)).abs().max().item(),
        "synced_across_ranks": (every_synced - every_synced[0]).abs().max().item(),
        "params_across_ranks": (every_param - every_param[0]).abs().max().item(),
        "grad_scale": every_own.abs().max().item(),
    }


def main(clips: str, config: str, out: str) -> int:
    out_dir = Path(out)
    report = gradient_check(Path(clips), Path(config), out_dir)
    common = ["--clips", clips, "--split", "all", "--out", str(out_dir / "run"), "--no-progress"]
    train_cmd.main(common + ["--config", config, "--steps", "2"])
    train_cmd.main(common + ["--resume", str(out_dir / "run"), "--steps", "3"])
    (out_dir / f"rank{report['rank']}.json").write_text(json.dumps(report) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:4]))

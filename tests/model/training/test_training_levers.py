"""The loop's speed levers leave the update unchanged; timed resumable checkpoints; resuming the
default recipe's run from the later of its checkpoints."""

from __future__ import annotations

import dataclasses
import json

import pytest
import torch
from pipeline_factory import FakeStore, make_sample, tiny_pipeline

from dtwm_model.network.inputs import InputBuilder
from dtwm_model.network.pipeline_config import TrainConfig
from dtwm_model.training.train_levers import TrainLevers
from dtwm_model.training.trainer import LAST_CHECKPOINT, Trainer, make_optimizer


@pytest.mark.parametrize("implementation", ["foreach", "fused"])
def test_adamw_implementations_take_the_same_steps(implementation):
    g = torch.Generator().manual_seed(0)
    init = [torch.randn(5, 3, generator=g), torch.randn(7, generator=g)]
    grads = [[torch.randn(p.shape, generator=g) for p in init] for _ in range(4)]
    cfg = TrainConfig(learning_rate=1e-2, warmup_steps=0)
    out = {}
    for impl in ("default", implementation):
        ps = [torch.nn.Parameter(p.clone()) for p in init]
        opt = make_optimizer({"a": ps}, cfg, implementation=impl)
        for step in grads:
            for p, gr in zip(ps, step):
                p.grad = gr.clone()
            opt.step()
        out[impl] = [p.detach() for p in ps]
    for a, b in zip(out["default"], out[implementation]):
        torch.testing.assert_close(a, b, rtol=1e-6, atol=1e-7)
    with pytest.raises(ValueError, match="adamw"):
        TrainLevers(adamw="sparse")
    with pytest.raises(ValueError, match="threads"):
        TrainLevers(threads=0)


def _trainer(tmp_path, levers=None, seed=0):
    samples = [make_sample(s, clip_id=f"Home/t/ep/{s:03d}") for s in range(2)]
    cfg, model, codec, text, stats = tiny_pipeline(seed=seed, samples=samples)
    cfg.train = dataclasses.replace(cfg.train, batch_size=2, log_every=1, save_every=100)
    builder = InputBuilder(codec, stats, (cfg.height, cfg.width), pathway=model.tactile, anchored=True)
    store = FakeStore(samples)
    return Trainer(cfg, model, builder, text, store, store.clip_ids, tmp_path, stats=stats, levers=levers)


def test_timed_checkpoints_resume_the_step_count_and_the_log(tmp_path):
    from dtwm_model.checkpoint import read_trainer_state
    from dtwm_model.training.train_default import resume_point

    run = tmp_path / "run"
    trainer = _trainer(run, levers=TrainLevers.fast())
    assert trainer.ema is not None and trainer.ema.foreach
    trainer.train(2, progress=False, checkpoint_every_s=1e-9)  # every step but the last
    assert read_trainer_state(run / LAST_CHECKPOINT)["step"] == 1
    assert resume_point(run) == run  # the final save (step 2) is later than checkpoints/last
    import shutil

    shutil.rmtree(run / "training_state")  # as a killed run would leave it: only the timed one
    assert resume_point(run) == run / LAST_CHECKPOINT
    resumed = _trainer(run, levers=TrainLevers.fast(), seed=1)
    assert resumed.resume(run / LAST_CHECKPOINT) == 1
    resumed.train(3, progress=False)
    log = [json.loads(x) for x in (run / "training_log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in log] == [1, 2, 3]  # step 2 of the first run rewritten, then 3
    assert read_trainer_state(run)["step"] == 3


def test_train_default_resume_needs_work(capsys):
    from dtwm_model.training.train_default import parse_args

    with pytest.raises(SystemExit):
        parse_args(["--out", "x", "--resume"])
    assert "--work" in capsys.readouterr().err
    args = parse_args(["--out", "x", "--resume", "--work", "w", "--windows", "sliding"])
    assert args.resume and args.windows == "sliding" and args.checkpoint_minutes == 10.0


@pytest.mark.parametrize("load,own,expect", [
    (2.1, 2, "torch"),   # two free cores, the trainer's own two threads in the load: keep them
    (3.2, 2, 1),         # a core's worth of other work beside them: one thread
    (1.2, 1, "torch"),   # the other work ended (one thread running): back to torch's
    (15.0, 1, 1),        # an oversubscribed machine: one
])
def test_busy_threads_apply_only_for_load_beyond_the_trainer_s_own_threads(monkeypatch, load, own, expect):
    """``busy_threads`` reads the load average less this process's intra-op threads: counting
    them, two free cores always looked oversubscribed (0.63x today's samples/s)."""
    import os

    from dtwm_model.training import train_levers as L

    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    monkeypatch.setattr(os, "getloadavg", lambda: (load, load, load))
    monkeypatch.setattr(L.torch, "get_num_threads", lambda: own)
    monkeypatch.setattr(L, "_TORCH_THREADS", 2)
    got = TrainLevers.fast().chosen_threads()
    assert got == (2 if expect == "torch" else expect)
    assert TrainLevers().chosen_threads() == 2  # without busy_threads: never switches

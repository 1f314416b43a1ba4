"""Loss weights, K sampling, the flow-matching objective, one train step and resume."""

from __future__ import annotations

import dataclasses
import json
from collections import Counter

import numpy as np
import pytest
import torch
from pipeline_factory import FakeStore, make_sample, tiny_pipeline

from dtwm_data import keys
from dtwm_model.network.inputs import InputBuilder
from dtwm_model.network.pipeline_config import TrainConfig
from dtwm_model.training.trainer import (
    FlowMatchingObjective,
    Trainer,
    hand_heatmap,
    loss_weights,
    make_lr_scheduler,
    make_optimizer,
    pixel_weights,
    sample_observed_k,
    temporal_weights,
)


def test_temporal_weights_by_latent_frame():
    cfg = TrainConfig()
    w = temporal_weights(13, torch.tensor([12, 40]), cfg)
    assert w[0].tolist() == pytest.approx([0.0] * 4 + [1.0] * 4 + [0.2] * 5)  # m = 3: chunk 4..7
    assert w[1].tolist() == pytest.approx([0.0] * 11 + [1.0] * 2)  # m = 10: chunk cut by the clip


def test_hand_heatmap_unit_peak_and_validity():
    # hand at the centre of cell (3, 5) of a 12 x 16 grid
    cen = torch.tensor([[[[3.5 / 12, 5.5 / 16], [10.5 / 12, 14.5 / 16]]]])  # (B=1, T=1, 2, 2)
    valid = torch.tensor([[[True, False]]])
    heat = hand_heatmap(cen, valid, (12, 16), sigma=2.4)
    assert heat.shape == (1, 1, 12, 16)
    assert heat[0, 0, 3, 5].item() == pytest.approx(1.0)
    assert heat.max().item() == pytest.approx(1.0)
    assert heat[0, 0, 3, 5 + 2].item() == pytest.approx(np.exp(-4 / (2 * 2.4**2)), rel=1e-5)
    assert heat[0, 0, 10, 14].item() < 1e-3  # the invalid right hand adds nothing at its centre


def test_loss_weight_peaks_at_six_on_a_hand():
    cfg, model, codec, text, stats = tiny_pipeline()
    builder = InputBuilder(codec, stats, (cfg.height, cfg.width))
    inp = builder.training_inputs(builder.encode_clip(make_sample(1)), 12)
    w = loss_weights(inp, dataclasses.replace(cfg.train, weight_later=0.2, hand_weight=5.0))  # the paper's
    assert w.shape == (1, 1, 13, 12, 16)
    assert (w[:, :, :4] == 0).all()
    first, later = w[0, 0, 4:8], w[0, 0, 8:]
    assert first.max().item() == pytest.approx(6.0, abs=0.15)  # 1 + 5 at the hand's cell
    assert first.min().item() == pytest.approx(1.0, abs=1e-3)  # far from both hands
    assert later.max().item() == pytest.approx(1.2, abs=0.03)


def test_k_sampling_is_uniform_over_choices():
    rng = np.random.default_rng(0)
    draws = Counter(sample_observed_k(rng) for _ in range(5500))
    assert set(draws) == set(keys.TRAIN_K_CHOICES)
    assert all(400 < n < 600 for n in draws.values())  # 500 expected each


class SpyModel(torch.nn.Module):
    """Records its input and returns zeros of the latent shape."""

    def __init__(self, z):
        super().__init__()
        self.z, self.w = z, torch.nn.Parameter(torch.zeros(()))

    def forward(self, x, t, text, k, tactile=None, observed_cache=None):
        self.seen = (x.detach(), t.detach())
        return x[:, : self.z] * 0 + self.w


def test_flow_matching_objective_builds_x_t_and_velocity_target():
    cfg, model, codec, text, stats = tiny_pipeline()
    builder = InputBuilder(codec, stats, (cfg.height, cfg.width))
    inp = builder.training_inputs(builder.encode_clip(make_sample(2)), 16)
    obj = FlowMatchingObjective(cfg.train)
    spy = SpyModel(cfg.model.latent_channels)
    g = torch.Generator().manual_seed(5)
    loss, _ = obj(spy, inp, torch.zeros(1, 32, 32), g)
    g = torch.Generator().manual_seed(5)
    sigma, timestep = obj.sample_sigmas(1, g)
    noise = torch.randn(inp.latents.shape, generator=g)
    x, t = spy.seen
    z, m = cfg.model.latent_channels, 16 // 4
    expected = (1 - sigma) * inp.latents + sigma * noise
    torch.testing.assert_close(x[:, :z, m + 1:], expected[:, :, m + 1:])
    torch.testing.assert_close(x[:, :z, : m + 1], inp.latents[:, :, : m + 1], rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(t, timestep)
    w = loss_weights(inp, cfg.train)
    target = noise - inp.latents
    ref = (w * target**2).sum() / (w.sum() * z)
    torch.testing.assert_close(loss, ref)
    # the paper's shift 12 skews sigma towards noise; the tiny preset's 3 puts ~25 % below 0.5
    sig, ts = FlowMatchingObjective(TrainConfig(shift=12.0)).sample_sigmas(4000, torch.Generator().manual_seed(0))
    assert sig.mean() > 0.8 and torch.allclose(ts, sig * 1000)
    sig, _ = obj.sample_sigmas(4000, torch.Generator().manual_seed(0))
    assert 0.2 < float((sig < 0.5).float().mean()) < 0.3


def test_anchored_objective_scores_x0_against_the_anchor():
    """x0_anchored: the loss is the weighted error of reference + output against the clean
    latents, so a zero output (an untrained model) costs exactly the "hold frame K" error."""
    cfg, model, codec, text, stats = tiny_pipeline()
    builder = InputBuilder(codec, stats, (cfg.height, cfg.width), anchored=True)
    inp = builder.training_inputs(builder.encode_clip(make_sample(2)), 12)
    obj = FlowMatchingObjective(cfg.train, prediction="x0_anchored")
    spy = SpyModel(cfg.model.latent_channels)
    loss, _ = obj(spy, inp, torch.zeros(1, 32, 32), torch.Generator().manual_seed(5))
    w = loss_weights(inp, cfg.train)
    ref = (w * (inp.reference - inp.latents) ** 2).sum() / (w.sum() * cfg.model.latent_channels)
    torch.testing.assert_close(loss, ref)
    assert loss > 0  # the sample moves after K: holding frame K is not free


def test_pixel_l1_objective_is_the_decoded_absolute_error():
    """pixel_l1: the weighted mean absolute pixel error of the decoded x0 change; a zero output
    costs exactly the held frame's pixel error of each predicted latent."""
    cfg, model, codec, text, stats = tiny_pipeline()
    builder = InputBuilder(codec, stats, (cfg.height, cfg.width), anchored=True)
    inp = builder.training_inputs(builder.encode_clip(make_sample(2)), 12)
    tc = dataclasses.replace(cfg.train, loss="pixel_l1")
    obj = FlowMatchingObjective(tc, prediction="x0_anchored", codec=codec)
    spy = SpyModel(cfg.model.latent_channels)
    loss, _ = obj(spy, inp, torch.zeros(1, 32, 32), torch.Generator().manual_seed(5))
    w = pixel_weights(loss_weights(inp, tc), codec.spatial_factor, codec.temporal_factor)
    err = (codec.decode_difference(inp.reference - inp.latents)).abs()
    assert w.shape[2:] == err.shape[2:]
    torch.testing.assert_close(loss, (w * err).sum() / (w.sum() * 3))
    assert loss > 0
    with pytest.raises(ValueError, match="pixel_l1"):
        FlowMatchingObjective(tc, prediction="velocity", codec=codec)


def test_mean_sigma_share_puts_draws_at_sigma_one():
    obj = FlowMatchingObjective(TrainConfig(shift=3.0, mean_sigma_share=0.5))
    sig, ts = obj.sample_sigmas(4000, torch.Generator().manual_seed(0))
    share = float((sig == 1.0).float().mean())
    assert 0.45 < share < 0.56 and torch.allclose(ts, sig * 1000)
    with pytest.raises(ValueError, match="mean_sigma_share"):
        TrainConfig(mean_sigma_share=1.5)
    with pytest.raises(ValueError, match="loss"):
        TrainConfig(loss="l2")


def test_ema_checkpoint_heldout_check_and_sampler_choice(tmp_path):
    """With an EMA the checkpoint holds the average (the live weights go to training_state);
    the held-out check is logged and the better sampler mode is stored in the config."""
    from dtwm_model import checkpoint as ckpt
    from dtwm_model.training.heldout import HeldOutCheck

    trainer, _ = _trainer(tmp_path / "run")
    assert trainer.ema is not None
    trainer.tc.eval_every = 2
    trainer.heldout = HeldOutCheck([make_sample(7)], sampled_steps=2)
    trainer.train(2, progress=False)
    log = [json.loads(x) for x in (tmp_path / "run" / "training_log.jsonl").read_text().splitlines()]
    check = next(r["heldout"] for r in log if "heldout" in r)
    assert set(check) == {"n", "mean", "sampled"} and check["mean"]["steps"] == 1
    assert check["mean"]["held_psnr"] == check["sampled"]["held_psnr"]
    chosen = next(r for r in log if "sampler_mode" in r)
    assert ckpt.read_config(tmp_path / "run").sampler.num_inference_steps == chosen["num_inference_steps"]
    saved = ckpt.read_trained_parameters(tmp_path / "run")
    live = trainer_state(trainer)
    assert any(not torch.equal(saved[k], live[k]) for k in live)  # the average, not the live weights


def test_warmup_then_constant():
    p = torch.nn.Parameter(torch.zeros(2))
    cfg = TrainConfig(warmup_steps=4, learning_rate=1.0)
    opt = make_optimizer({"a": [p]}, cfg)
    sched = make_lr_scheduler(opt, cfg)
    lrs = []
    for _ in range(6):
        lrs.append(sched.get_last_lr()[0])
        opt.step()
        sched.step()
    assert lrs == [0.25, 0.5, 0.75, 1.0, 1.0, 1.0]
    assert opt.param_groups[0]["betas"] == (0.9, 0.999) and opt.param_groups[0]["weight_decay"] == 0.01


def _trainer(tmp_path, seed=0):
    samples = [make_sample(s, clip_id=f"Home/t/ep/{s:03d}") for s in range(2)]
    cfg, model, codec, text, stats = tiny_pipeline(seed=seed, samples=samples)
    cfg.train = dataclasses.replace(cfg.train, batch_size=2, log_every=1, save_every=100)
    builder = InputBuilder(codec, stats, (cfg.height, cfg.width), pathway=model.tactile)
    store = FakeStore(samples)
    return Trainer(cfg, model, builder, text, store, store.clip_ids, tmp_path, stats=stats), store


def test_train_step_save_and_resume_round_trip(tmp_path):
    from dtwm_model.network.loading import trainable_state_dict

    trainer, store = _trainer(tmp_path / "run")
    before = {k: v.clone() for k, v in trainer_state(trainer).items()}
    trainer.train(2, progress=False)
    after = trainer_state(trainer)
    assert any(not torch.equal(before[k], after[k]) for k in before)  # something was trained
    assert store.loads == 2  # each clip decoded and encoded once, then served from the cache
    log = [json.loads(x) for x in (tmp_path / "run" / "training_log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in log] == [1, 2]
    assert all(np.isfinite(r["loss"]) and r["lr"] > 0 and r["seconds"] > 0 for r in log)

    resumed, _ = _trainer(tmp_path / "run", seed=1)  # different init: resume must overwrite it
    assert resumed.resume(tmp_path / "run") == 2
    for k, v in trainable_state_dict(resumed.raw_model).items():
        torch.testing.assert_close(v, after[k], rtol=0, atol=0)
    s0, s1 = trainer.optimizer.state_dict(), resumed.optimizer.state_dict()
    for i, st in s0["state"].items():
        torch.testing.assert_close(st["exp_avg"], s1["state"][i]["exp_avg"], rtol=0, atol=0)
    assert resumed.lr_scheduler.get_last_lr() == trainer.lr_scheduler.get_last_lr()
    resumed.train(3, progress=False)
    steps = [json.loads(x)["step"] for x in (tmp_path / "run" / "training_log.jsonl").read_text().splitlines()]
    assert steps == [1, 2, 3]


def trainer_state(trainer):
    from dtwm_model.network.loading import trainable_state_dict

    return {k: v.detach().clone() for k, v in trainable_state_dict(trainer.raw_model).items()}


def test_negative_prompt_dropout(tmp_path):
    trainer, _ = _trainer(tmp_path)
    trainer.tc.negative_prompt_prob = 0.0
    assert all(p != trainer.cfg.sampler.negative_prompt for p in trainer.next_batch().prompts)
    trainer.tc.negative_prompt_prob = 1.0
    assert trainer.next_batch().prompts == [trainer.cfg.sampler.negative_prompt] * 2

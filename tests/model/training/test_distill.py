"""Few-step distillation on a micro model: sigma levels, the objective learns, save / resume,
the student loaded beside the teacher, and guidance folded into one branch."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from pipeline_factory import make_sample, perturb_model, tiny_pipeline

from dtwm_data.clip_window import window_from_clip
from dtwm_model.inference.predictor import Predictor
from dtwm_model.training.distill import (
    STUDENT_FILE,
    STUDENT_META,
    DistillConfig,
    Distiller,
    read_student,
    resume_mismatch,
    student_sigmas,
)


def _predictor(seed=0):
    cfg, model, codec, text, stats = tiny_pipeline(seed)
    perturb_model(model, scale=0.02)
    return Predictor(cfg, model.eval().requires_grad_(False), codec, text, stats)


def test_student_sigmas_are_the_levels_the_sampler_runs_the_model_at(monkeypatch):
    p = _predictor()
    window = window_from_clip(make_sample(3))
    seen = set()
    forward = type(p.model).forward

    def record(self, x, timestep, *args, **kwargs):
        seen.update(round(float(t) / 1000.0, 4) for t in timestep.flatten())
        return forward(self, x, timestep, *args, **kwargs)

    monkeypatch.setattr(type(p.model), "forward", record)
    for n in (1, 2, 4):
        p.configure(num_inference_steps=n).predict(window)
    levels = student_sigmas((1, 2, 4), shift=p.cfg.sampler.shift)
    assert {round(float(s), 4) for s in levels} == seen
    assert len(levels) == 4 and float(levels[0]) == 1.0  # 1 / 2 / 4 steps share sigma 1 and the last


def test_config_refuses_bad_values_by_name():
    with pytest.raises(ValueError, match="teacher_steps"):
        DistillConfig(teacher_steps=0)
    with pytest.raises(ValueError, match="student_steps"):
        DistillConfig(student_steps=())
    with pytest.raises(ValueError, match="unknown field"):
        DistillConfig.from_dict({"teacher_step": 3})


def test_one_step_distillation_learns_saves_and_resumes(tmp_path, monkeypatch):
    teacher = _predictor()
    windows = [window_from_clip(make_sample(s)) for s in (3, 4)]
    cfg = DistillConfig(teacher_steps=2, student_steps=(1,), max_steps=6, batch_size=1,
                        draws_per_window=1, learning_rate=3e-3, save_every=3)
    d = Distiller(teacher, windows, cfg, tmp_path)
    d.make_targets(progress=False)
    assert len(d.targets) == 2
    # the target is the teacher's own 2-step result from the stored noise
    gen_seed = int(np.random.default_rng([0, 0, 0]).integers(2**62))
    teacher.configure(num_inference_steps=2)
    inputs = teacher.builder.window_inputs(windows[0])
    pos, neg = teacher.prompt_embeddings(inputs.prompts[0])
    ref = teacher.sampler(teacher.model, inputs, pos, neg, generator=torch.Generator().manual_seed(gen_seed))
    torch.testing.assert_close(d.targets[0].x0, ref.latents.float())
    one = [d.targets[0]]
    with torch.no_grad():
        before = float(d.loss(one, torch.ones(1)))
    d.train(progress=False)
    with torch.no_grad():
        after = float(d.loss(one, torch.ones(1)))
    assert after < before
    assert (tmp_path / STUDENT_FILE).is_file() and (tmp_path / STUDENT_META).is_file()
    weights, meta = read_student(tmp_path)
    assert meta["step"] == 6 and len(meta["losses"]) == 6
    # the cached targets fix teacher steps, guidance, seed and draws; the rest may change
    assert resume_mismatch(tmp_path, DistillConfig(**{**cfg.to_dict(), "max_steps": 9, "learning_rate": 1e-3})) is None
    why = resume_mismatch(tmp_path, DistillConfig(**{**cfg.to_dict(), "seed": 5}))
    assert why is not None and "seed=0" in why and "new --out" in why
    assert resume_mismatch(tmp_path / "fresh", cfg) is None
    # resume: same step, same weights, cached targets (the teacher is not run again)
    d2 = Distiller(teacher, windows, DistillConfig(**{**cfg.to_dict(), "max_steps": 7}), tmp_path)
    assert d2.resume() == 6
    from dtwm_model.inference.sampler import DTWMSampler

    def no_teacher(*args, **kwargs):
        raise AssertionError("the teacher ran again instead of reading the cached targets")

    monkeypatch.setattr(DTWMSampler, "__call__", no_teacher)
    d2.make_targets(progress=False)
    torch.testing.assert_close(d2.targets[1].x0, d.targets[1].x0)
    for name, value in weights.items():
        torch.testing.assert_close(dict(d2.student.named_parameters())[name].detach(), value)


def test_the_student_loads_beside_the_teacher_and_folds_guidance(tmp_path):
    teacher = _predictor()
    window = window_from_clip(make_sample(3))
    cfg = DistillConfig(teacher_steps=1, student_steps=(1,), max_steps=2, batch_size=1,
                        draws_per_window=1, guidance_scale=6.0, learning_rate=1e-2)
    d = Distiller(teacher, [window], cfg, tmp_path)
    d.make_targets(progress=False)
    d.train(progress=False)
    teacher.configure(num_inference_steps=2, guidance_scale=6.0)
    taught = teacher.predict(window).frames
    assert teacher.predict(window).timings["model_calls"] == 2  # guided: one batched call per step
    teacher.load_student(tmp_path)
    assert teacher.weights == "teacher"
    np.testing.assert_array_equal(teacher.predict(window).frames, taught)  # teacher unchanged
    student = teacher.configure(weights="student").predict(window)
    assert student.timings["model_calls"] == 2  # one branch per step: guidance is folded in
    assert not np.array_equal(student.frames, taught)
    teacher.configure(weights="teacher")
    np.testing.assert_array_equal(teacher.predict(window).frames, taught)  # and back


def test_asking_for_a_missing_student_names_the_file():
    p = _predictor()
    with pytest.raises(ValueError, match="student.safetensors"):
        p.configure(weights="student")
    with pytest.raises(ValueError, match="weights must be one of"):
        p.configure(weights="pupil")

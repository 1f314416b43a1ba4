"""Few-step students distilled from the multi-step teacher (flow matching, guidance folded in).

Method: **trajectory-endpoint distillation on the teacher's own coupling** (the "reflow"
distillation of rectified flow, Liu et al. 2022, with the student initialised from the
teacher). For each training window and noise draw eps the teacher runs its full sampler
(``teacher_steps`` Euler steps, classifier-free guidance ``guidance_scale`` against the negative
prompt) and lands on x0_T. The pair (eps, x0_T) fixes a straight path
x_s = (1 - s) x0_T + s eps; the student sees x_s at the sigma levels of its 1-, 2- and 4-step
Euler schedules (shift as the sampler's) with the *conditional* prompt only and is trained to
output x0_T. Why this one:

* An Euler step from s to s' with an exact x0 estimate stays on that straight line, so one
  objective serves every few-step schedule: 1, 2 and 4 steps all aim at the teacher's result.
  Progressive distillation needs one training round per halving (30 -> 15 -> ... -> 1), each
  with its own teacher runs; consistency / shortcut distillation need step-size conditioning or
  a target network -- neither fits a 15-minute CPU budget.
* The tiny preset's output *is* an x0 estimate (frame K's latents + a change), so the student's
  target is exactly what its output means; a velocity model (the full preset) is handled by the
  same ``parameterisation.predicted_x0``.
* Guidance is folded in: the teacher's targets are guided, the student gets one branch, so one
  forward per step replaces the batched pair. The scale is fixed per student (``guidance_scale``,
  stored in ``student.json``: 1.0 for the tiny default, 6.0 for the paper's setting); it is not a
  student input (a guidance embedding would change the backbone's conditioning path).

Files beside the teacher's in a checkpoint folder: ``student.safetensors`` (the student's
trained parameters, same names as ``model.safetensors``), ``student.json`` (the
:class:`DistillConfig`, step, seconds, loss history) and ``distill_state/`` (optimizer state and
the cached teacher targets, for resuming; safe to delete).
"""

from __future__ import annotations

import copy
import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from dtwm_model.checkpoint import DISTILL_STATE_DIR as STATE_DIR
from dtwm_model.checkpoint import (
    STUDENT_FILE,
    STUDENT_META,
    has_student,
    read_safetensors,
    read_state_file,
    read_student,
    save_tensors,
)
from dtwm_model.inference.sampler import DTWMSampler, make_scheduler
from dtwm_model.network.inputs import ModelInputs
from dtwm_model.network.loading import load_trainable_state_dict, trainable_parameter_groups, trainable_state_dict
from dtwm_model.network.parameterisation import predicted_x0
from dtwm_model.network.pipeline_config import DistillConfig

from .build import training_clip_ids
from .trainer import TrainerState

__all__ = ["DistillConfig", "Distiller", "STUDENT_FILE", "STUDENT_META", "has_student",
           "read_student", "resume_mismatch", "student_sigmas", "training_windows"]

def student_sigmas(steps: tuple[int, ...], shift: float, num_train_timesteps: int = 1000) -> torch.Tensor:
    """The distinct sigma levels (descending) the student meets in its few-step schedules: what
    ``FlowMatchEulerDiscreteScheduler.set_timesteps`` gives the sampler for each step count."""
    levels = set()
    for n in steps:
        sched = make_scheduler(shift, num_train_timesteps)
        sched.set_timesteps(n)
        levels |= {round(float(s), 6) for s in sched.sigmas[:-1]}
    return torch.tensor(sorted(levels, reverse=True))


def resume_mismatch(out: str | Path, cfg: DistillConfig) -> str | None:
    """Why the student in ``out`` cannot be resumed with ``cfg`` (None when it can, or when
    there is none): the cached teacher targets were made with its teacher steps, guidance,
    seed and draws, which must not change."""
    if not (Path(out) / STUDENT_META).is_file():
        return None
    _, meta = read_student(out)
    old = DistillConfig.from_dict(meta["config"])
    if (old.teacher_steps, old.guidance_scale, old.seed, old.draws_per_window) == \
            (cfg.teacher_steps, cfg.guidance_scale, cfg.seed, cfg.draws_per_window):
        return None
    return (f"{out}: resuming a student distilled with teacher_steps={old.teacher_steps}, "
            f"guidance={old.guidance_scale}, seed={old.seed}, draws={old.draws_per_window}; "
            f"pass the same values or a new --out")


def training_windows(clips: str | Path, split: str, max_windows: int, observed_k: int) -> list:
    """The observed windows (K = ``observed_k``) of the first ``max_windows`` clips of ``split``
    of the clip cache ``clips``: what the teacher's targets are made from."""
    from dtwm_data.clip_window import window_from_clip
    from dtwm_data.clips import ClipStore


    store = ClipStore(clips)
    ids = training_clip_ids(store, split, max_windows)
    return [window_from_clip(store.load(c), observed_k) for c in ids]


@dataclass
class _Target:
    inputs: object
    """``ModelInputs`` of the window (CPU)."""
    text: torch.Tensor
    """(1, L, D) conditional prompt embedding."""
    noise: torch.Tensor
    """(1, z, T, h, w) the teacher's initial noise."""
    x0: torch.Tensor
    """(1, z, T, h, w) the teacher's result from that noise."""


class Distiller:
    """Distils ``predictor``'s model (the teacher) into a student over ``windows``.

    ``windows``: observed windows (``dtwm_data.window.ObservedWindow``, K = the sampler's
    ``observed_k``) the targets are made from. ``out``: the checkpoint folder the student goes
    into (the teacher's files are expected there already)."""

    def __init__(self, predictor, windows: list, cfg: DistillConfig, out: str | Path):

        if not windows:
            raise ValueError("Distiller: no training windows")
        self.teacher, self.windows, self.cfg, self.out = predictor, list(windows), cfg, Path(out)
        self.student = copy.deepcopy(predictor.model).train()
        self.params = [p for ps in trainable_parameter_groups(self.student).values() for p in ps]
        for p in self.params:
            p.requires_grad_(True)
        self.optimizer = torch.optim.AdamW(self.params, lr=cfg.learning_rate, weight_decay=0.0)
        self.sigmas = student_sigmas(cfg.student_steps, predictor.cfg.sampler.shift,
                                     predictor.cfg.train.num_train_timesteps)
        self.targets: list[_Target] = []
        self.state = TrainerState()

    # ----------------------------------------------------------------------- targets
    @torch.no_grad()
    def make_targets(self, progress: bool = True) -> None:
        """Run the teacher once per (window, draw). Noise, result and prompt embedding are
        cached in ``distill_state/targets.safetensors`` (a resumed run skips the teacher); the
        window inputs are rebuilt, which is cheap and deterministic."""
        from tqdm.auto import tqdm


        p, cfg = self.teacher, self.cfg
        k = p.cfg.sampler.observed_k
        jobs = [(w, d) for w in range(len(self.windows)) for d in range(cfg.draws_per_window)]
        inputs = [p.builder.window_inputs(self.windows[w], k) for w in range(len(self.windows))]
        cache = self.out / STATE_DIR / "targets.safetensors"
        if cache.is_file():
            saved = read_safetensors(cache)
            if len(saved["x0"]) == len(jobs):
                self.targets = [_Target(inputs[w], saved["text"][i:i + 1], saved["noise"][i:i + 1],
                                        saved["x0"][i:i + 1]) for i, (w, _) in enumerate(jobs)]
                return
        sampler_cfg = dataclasses.replace(p.cfg.sampler, num_inference_steps=cfg.teacher_steps,
                                          guidance_scale=cfg.guidance_scale)
        sampler = DTWMSampler(sampler_cfg, p.cfg.train.num_train_timesteps)
        for w, d in tqdm(jobs, desc=f"teacher targets ({cfg.teacher_steps} steps)", disable=not progress):
            pos, neg = p.prompt_embeddings(inputs[w].prompts[0], cfg.guidance_scale)
            seed = int(np.random.default_rng([cfg.seed, w, d]).integers(2**62))
            noise = sampler.initial_noise(inputs[w].reference.shape, torch.Generator().manual_seed(seed),
                                          "cpu", torch.float32)
            out = sampler(p.model, inputs[w].to(p.device), pos, neg,
                          generator=torch.Generator().manual_seed(seed))
            self.targets.append(_Target(inputs[w], pos.float().cpu(), noise, out.latents.float().cpu()))
        cache.parent.mkdir(parents=True, exist_ok=True)
        save_tensors({name: torch.cat([getattr(t, name) for t in self.targets])
                       for name in ("text", "noise", "x0")}, cache)

    # -------------------------------------------------------------------------- step
    def loss(self, batch: list[_Target], sigma: torch.Tensor) -> torch.Tensor:
        """Mean squared error of the student's x0 estimate against the teacher's result over
        the predicted latents, at noise levels ``sigma`` (B,) on the straight (eps, x0_T) path."""
        device = self.teacher.device
        inputs = ModelInputs.cat([t.inputs for t in batch]).to(device)
        x0 = torch.cat([t.x0 for t in batch]).to(device)
        noise = torch.cat([t.noise for t in batch]).to(device)
        text = torch.cat([t.text for t in batch]).to(device)
        s = sigma.to(device).view(-1, 1, 1, 1, 1)
        x_s = (1.0 - s) * x0 + s * noise
        k = inputs.observed_k
        out = self.student(inputs.model_input(x_s), (sigma * self.teacher.cfg.train.num_train_timesteps).to(device),
                           text, k, tactile=inputs.tactile)
        est = predicted_x0(self.student.cfg.prediction, out.float(), x_s.float(), s.float(),
                           inputs.reference.float())
        predicted = (~inputs.observed_mask()).float()
        err = ((est - x0) ** 2) * predicted
        return err.sum() / (predicted.sum() * err.shape[1] * err.shape[3] * err.shape[4]).clamp_min(1.0)

    def train_step(self, rng: np.random.Generator) -> float:
        idx = rng.integers(len(self.targets), size=self.cfg.batch_size)
        sigma = self.sigmas[rng.integers(len(self.sigmas), size=self.cfg.batch_size)]
        loss = self.loss([self.targets[int(i)] for i in idx], sigma.float())
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.params, self.cfg.max_grad_norm)
        self.optimizer.step()
        return float(loss.detach())

    def train(self, max_seconds: float | None = None, progress: bool = True) -> TrainerState:
        """Optimise to ``max_steps`` (or until ``max_seconds`` pass), saving on the way."""
        from tqdm.auto import tqdm

        t0, start = time.monotonic(), self.state.step
        bar = tqdm(total=self.cfg.max_steps, initial=start, desc="distil", disable=not progress)
        while self.state.step < self.cfg.max_steps:
            # per-step stream: a resumed run draws what an uninterrupted one would have
            rng = np.random.default_rng([self.cfg.seed, 1, self.state.step])
            ts = time.monotonic()
            self.state.losses.append(round(self.train_step(rng), 6))
            self.state.step += 1
            self.state.seconds += time.monotonic() - ts
            bar.update(1)
            bar.set_postfix(loss=self.state.losses[-1])
            out_of_time = max_seconds is not None and time.monotonic() - t0 > max_seconds
            if self.state.step % self.cfg.save_every == 0 or out_of_time:
                self.save()
            if out_of_time:
                break
        bar.close()
        if self.state.step % self.cfg.save_every:
            self.save()
        return self.state

    # ---------------------------------------------------------------- save / resume
    def save(self) -> Path:

        self.out.mkdir(parents=True, exist_ok=True)
        save_tensors(trainable_state_dict(self.student), self.out / STUDENT_FILE)
        meta = {"config": self.cfg.to_dict(), "step": self.state.step,
                "seconds": round(self.state.seconds, 2), "sigmas": [round(float(s), 4) for s in self.sigmas],
                "losses": self.state.losses}
        (self.out / STUDENT_META).write_text(json.dumps(meta, indent=1) + "\n")
        (self.out / STATE_DIR).mkdir(exist_ok=True)
        torch.save(self.optimizer.state_dict(), self.out / STATE_DIR / "optimizer.pt")
        return self.out

    def resume(self) -> int:
        """Continue from the student, optimizer state and step in ``out`` (0 when none)."""

        if not has_student(self.out):
            return 0
        weights, meta = read_student(self.out)
        load_trainable_state_dict(self.student, weights, source=str(self.out / STUDENT_FILE))
        opt = self.out / STATE_DIR / "optimizer.pt"
        if opt.is_file():
            self.optimizer.load_state_dict(read_state_file(opt))
        self.state = TrainerState(step=int(meta["step"]), seconds=float(meta.get("seconds", 0.0)),
                            losses=list(meta.get("losses", [])))
        return self.state.step

"""``Predictor``: a checkpoint (or the bundled default) -> 36 predicted frames per observed window.

The facade the ROS node, the evaluation and ``dtwm predict`` use::

    predictor = Predictor.from_checkpoint(None)            # bundled tiny default, CPU
    predictor = Predictor.from_checkpoint("runs/full", device="cuda",
                                          transformer_path="Wan2.2-Fun-5B-InP/",
                                          vae_path="Wan2.2_VAE.pth",
                                          text_encoder_path="umt5-xxl/", guidance_scale=6.0)
    prediction = predictor.predict(window)                 # dtwm_data.window.ObservedWindow
    prediction.frames                                      # (36, H, W, 3) uint8 RGB, model resolution

Overrides (keyword arguments): ``num_inference_steps``, ``guidance_scale``, ``footprint_sigma``,
``tactile_scale``, ``seed``, ``use_kv_cache``, ``batch_guidance`` (``SamplerConfig`` fields), and
``weights``: ``"teacher"`` (the checkpoint's model) or ``"student"`` (its distilled few-step
student, ``student.safetensors``, ``dtwm_model.training.distill``; guidance is folded into the student, so
it runs one branch whatever ``guidance_scale`` says), and ``motion``: whether the checkpoint's
motion layer (``motion.safetensors``, ``dtwm_model.inference.motion``: hands and camera moved as wholes,
the transformer's frames blended in away from the hands) shapes the output (default: when the
checkpoint has one), and ``world_model``: which parts of the world model predict
(``WORLD_MODELS``): ``full`` (default), ``motion`` (the motion layer's forecast alone, no
transformer: no text, no sampler, far cheaper) or ``held`` (frame K repeated, the trivial
forecast). ``tactile_scale=0`` means no touch anywhere: the pathway is off and the motion layer's
hand head is its vision-only twin (``motion_vision.safetensors``; refused when the checkpoint
has none).

A checkpoint whose ``ModelConfig.anchor`` is ``motion`` predicts on top of the motion forecast
(``dtwm_model.inference.anchoring``): its reference latents encode the composite, and the output is
composite + dec(x0) - dec(reference) at the output size, with no guard around the hands.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from dtwm_data import keys
from dtwm_data.frame_size import parse_hw
from dtwm_model import checkpoint as ckpt
from dtwm_model.assemble import build_network, build_prompt_encoder, load_trained
from dtwm_model.network.codec import build_codec
from dtwm_model.network.inputs import InputBuilder, frames_to_tensor, prompt_for_task, resize_video, to_uint8
from dtwm_model.network.loading import load_trainable_state_dict, trainable_state_dict
from dtwm_model.network.pipeline_config import DTWMConfig, SamplerConfig

from .motion import MotionLayer, has_motion, has_vision_twin
from .sampler import DTWMSampler

__all__ = ["Predictor", "Prediction", "prompt_for_task"]

_OVERRIDES = ({f.name for f in dataclasses.fields(SamplerConfig)} - {"negative_prompt", "shift", "observed_k"}
              | {"weights", "motion", "world_model"})
WEIGHTS = ("teacher", "student")
WORLD_MODELS = ("full", "motion", "held")
"""``Predictor.world_model``: the whole model, the motion forecast alone, or frame K held."""


@dataclass
class Prediction:
    frames: np.ndarray
    """(36, H, W, 3) uint8 RGB predicted frames K+1 .. 48 at the model resolution (or the
    ``out_hw`` of ``predict``)."""
    timings: dict[str, float] = field(default_factory=dict)
    """Seconds per stage: inputs, text, cache, step_<i> (each denoising step), denoise (all
    steps), decode, total (+ model_calls, a count)."""
    observed_k: int = keys.OBSERVED_K
    """Last observed pixel frame."""
    prompt: str = ""
    """Instruction the prediction was conditioned on."""
    latents: torch.Tensor | None = None
    """(z, T, h, w) final latents (CPU float32)."""
    samples: np.ndarray | None = None
    """(S, 36, H, W, 3) uint8 every sample of ``predict(num_samples=S)`` (``frames`` is the
    first); None for one sample."""
    world_model: str = "full"
    """Which parts predicted (``WORLD_MODELS``)."""


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


class Predictor:
    """Model + codec + text encoder + channel statistics + sampler, ready for ``predict``."""

    def __init__(self, cfg: DTWMConfig, model, codec, text, stats, device: str | torch.device = "cpu"):
        self.cfg, self.model, self.codec, self.text, self.stats = cfg, model, codec, text, stats
        self.device = torch.device(device)
        self.builder = InputBuilder(codec, stats, (cfg.height, cfg.width), pathway=model.tactile,
                                    num_frames=keys.CLIP_FRAMES,
                                    anchored=cfg.model.prediction == "x0_anchored")
        self.weights = "teacher"
        self._states: dict[str, dict[str, torch.Tensor]] = {}
        """Trained parameters per weight set, kept only while a student is loaded (CPU copies)."""
        self.student_meta: dict | None = None
        self.motion_layer = None
        """The checkpoint's motion layer (``dtwm_model.inference.motion.MotionLayer``) or None."""
        self.vision_layer = None
        """Its vision-only twin (the hand head without the glove), used at tactile_scale 0."""
        self.use_motion = False
        self.world_model = "full"
        self.anchor = cfg.model.anchor if self.builder.anchored else "held"
        """'motion': the transformer predicts on top of the motion composite (``ModelConfig.anchor``)."""
        self.sampler = self._make_sampler()
        self.apply_sampler_settings()

    def _make_sampler(self) -> DTWMSampler:
        cfg = self.cfg.sampler
        if self.weights == "student":  # guidance is folded into the student: one branch
            cfg = dataclasses.replace(cfg, guidance_scale=1.0)
        return DTWMSampler(cfg, self.cfg.train.num_train_timesteps)

    def load_student(self, path: str | Path) -> dict:
        """Keep the teacher's and the student's trained parameters (``path/student.safetensors``)
        so ``configure(weights=...)`` can switch between them; returns the student's metadata."""

        weights, meta = ckpt.read_student(path)
        teacher = {k: v.detach().cpu().clone() for k, v in trainable_state_dict(self.model).items()}
        load_trainable_state_dict(self.model, weights, source=str(Path(path) / ckpt.STUDENT_FILE))
        load_trainable_state_dict(self.model, teacher, source="teacher")  # both load: checked once
        self._states = {"teacher": teacher, "student": weights}
        self.student_meta = meta
        return meta

    def _use_weights(self, name: str) -> None:

        if name not in WEIGHTS:
            raise ValueError(f"weights must be one of {WEIGHTS}, got {name!r}")
        if name == self.weights:
            return
        if name not in self._states:
            raise ValueError("weights='student': this checkpoint has no distilled student "
                             "(student.safetensors; make one with `dtwm distill`)")
        dtype = next(self.model.parameters()).dtype
        load_trainable_state_dict(self.model, {k: v.to(dtype) for k, v in self._states[name].items()},
                                  source=name)
        self.weights = name

    def apply_sampler_settings(self) -> None:
        """Push ``cfg.sampler``'s footprint width and tactile scale into the model (the rule:
        ``SamplerConfig.inference_settings``)."""
        s, tactile = self.cfg.sampler, self.model.tactile
        # A null width stays null for the pathway: sigma_eval in eval() (what the rule says),
        # sigma_train in train() (a distilled student trains from this model).
        tactile.set_sigma(s.footprint_sigma)
        tactile.set_scale(s.inference_settings(tactile.cfg.sigma_eval, tactile.cfg.scale)["tactile_scale"])

    @property
    def context_frames(self) -> int:
        """Camera frames before the observed window that the motion layer's camera forecast
        reads when a window carries them (``ObservedWindow.context``; 0: none wanted)."""
        wanted = self.use_motion or self.world_model == "motion"
        return self.motion_layer.cfg.camera_context if wanted and self.motion_layer is not None else 0

    @property
    def touchless(self) -> bool:
        """tactile_scale 0: no touch anywhere in the prediction."""
        return float(self.model.tactile.scale) == 0.0

    @property
    def active_motion_layer(self):
        """The motion layer predicting now: the vision-only twin at tactile_scale 0."""
        return self.vision_layer if self.touchless else self.motion_layer

    def _check_motion_parts(self) -> None:
        """Refuse a setting the checkpoint cannot serve, naming what is missing."""
        if self.anchor == "motion" and self.motion_layer is None:
            raise ValueError("this checkpoint's transformer is anchored on the motion forecast "
                             "(model.anchor 'motion') but it has no motion layer (motion.safetensors)")
        needs = self.world_model == "motion" or self.anchor == "motion" or \
            (self.use_motion and self.world_model == "full")
        if needs and self.motion_layer is None:
            raise ValueError("world_model='motion': this checkpoint has no motion layer "
                             "(motion.safetensors; make one with `dtwm train-motion`)")
        if needs and self.touchless and self.world_model != "held" and self.vision_layer is None:
            raise ValueError("tactile_scale=0 means no touch anywhere, but this checkpoint's motion "
                             "layer has no vision-only twin (motion_vision.safetensors; fit one with "
                             "`dtwm train-motion --vision-twin`), so its hand head would still read the "
                             "glove: refused")

    @property
    def publish_hw(self) -> tuple[int, int] | None:
        """The size the checkpoint asks its frames to be published at
        (``SamplerConfig.publish_size``), for an anchored model only (others always return the
        model resolution); None: the model resolution."""
        size = self.cfg.sampler.publish_size
        return None if size is None or not self.builder.anchored else parse_hw(size)

    def configure(self, **overrides) -> "Predictor":
        """Change sampler settings in place (same names as ``from_checkpoint``'s overrides)."""
        unknown = sorted(set(overrides) - _OVERRIDES)
        if unknown:
            raise TypeError(f"unknown predictor setting(s) {unknown}; choose from {sorted(_OVERRIDES)}")
        if "weights" in overrides:
            self._use_weights(overrides.pop("weights"))
        before = (self.use_motion, self.world_model, self.cfg.sampler)
        if "motion" in overrides:
            use = bool(overrides.pop("motion"))
            if use and self.motion_layer is None:
                raise ValueError("motion=True: this checkpoint has no motion layer (motion.safetensors; "
                                 "make one with `dtwm train-motion`)")
            if not use and self.anchor == "motion":
                raise ValueError("motion=False: this checkpoint's transformer predicts on top of the "
                                 "motion forecast (model.anchor 'motion'); use world_model='held' for "
                                 "frame K")
            self.use_motion = use
        if "world_model" in overrides:
            name = overrides.pop("world_model")
            if name not in WORLD_MODELS:
                raise ValueError(f"world_model must be one of {WORLD_MODELS}, got {name!r}")
            self.world_model = name
        self.cfg.sampler = dataclasses.replace(self.cfg.sampler, **overrides)
        self.apply_sampler_settings()
        try:
            self._check_motion_parts()
        except ValueError:  # refused: the predictor keeps predicting as before
            self.use_motion, self.world_model, self.cfg.sampler = before
            self.apply_sampler_settings()
            raise
        self.sampler = self._make_sampler()
        return self

    # ------------------------------------------------------------------------- loading
    @classmethod
    def from_checkpoint(cls, path: str | Path | None = None, device: str | torch.device = "cpu", *,
                        transformer_path: str | Path | None = None, vae_path: str | Path | None = None,
                        text_encoder_path: str | Path | None = None, dtype: torch.dtype | None = None,
                        cache_dir: str | Path | None = None, random_backbone: bool = False,
                        student: bool | None = None, **overrides) -> "Predictor":
        """Load a checkpoint folder (None = the bundled default).

        LoRA checkpoints need the frozen backbone: ``transformer_path`` (the original-format
        Wan2.2-Fun-5B-InP folder), and for the full config ``vae_path`` (Wan2.2_VAE.pth) and
        ``text_encoder_path`` (umt5-xxl folder) unless ``config.json`` names them.
        ``random_backbone=True`` builds a random backbone instead (benchmarks and tests).
        ``student``: also load the distilled student (None: when the folder has one; True: it
        must); ``weights="student"`` then predicts with it.
        """

        path = Path(path) if path is not None else ckpt.bundled_checkpoint()
        cfg = ckpt.read_config(path)
        device = torch.device(device)
        dtype = dtype or (torch.bfloat16 if device.type == "cuda" else torch.float32)
        if vae_path is not None:
            cfg.codec = dataclasses.replace(cfg.codec, vae_path=str(vae_path))
        if text_encoder_path is not None:
            cfg.text = dataclasses.replace(cfg.text, encoder_path=str(text_encoder_path))
        codec = build_codec(cfg.codec, state=ckpt.read_codec_state(path)).to(device)
        text = build_prompt_encoder(cfg, path, device, cache_dir=cache_dir)
        if transformer_path is None and not cfg.model.lora.dense and not random_backbone:
            raise FileNotFoundError(
                f"{path}: a LoRA checkpoint needs its frozen backbone; pass transformer_path= "
                f"(--transformer) with the original-format Wan2.2-Fun-5B-InP folder")
        model = load_trained(build_network(cfg, transformer_path, dtype), path, dtype)
        model.to(device=device, dtype=dtype).eval().requires_grad_(False)
        predictor = cls(cfg, model, codec, text, ckpt.read_stats(path), device)
        if student or (student is None and ckpt.has_student(path)):
            predictor.load_student(path)
        if has_motion(path) and predictor.builder.anchored:
            predictor.motion_layer = MotionLayer.load(path)
            predictor.use_motion = True
            if has_vision_twin(path):
                predictor.vision_layer = MotionLayer.load(path, twin=True)
        return predictor.configure(**overrides)

    # ------------------------------------------------------------------------- predict
    def prompt_embeddings(self, prompt: str, guidance_scale: float | None = None
                          ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """(conditional, negative or None) embeddings; the negative one only when guided
        (``guidance_scale``, default the sampler's effective one)."""
        scale = self.sampler.cfg.guidance_scale if guidance_scale is None else guidance_scale
        guided = scale != 1.0
        prompts = [prompt, self.cfg.sampler.negative_prompt] if guided else [prompt]
        emb = self.text(prompts).to(self.device)
        return emb[:1], (emb[1:] if guided else None)

    def anchored_frames(self, decoded: torch.Tensor, inputs, frame_k: np.ndarray | None, k: int,
                        out_hw: tuple[int, int] | None = None, base: torch.Tensor | None = None
                        ) -> torch.Tensor:
        """Pixel anchoring: the anchor plus the decoded change, (3, F, H', W') in [-1, 1].

        The change is dec(x0) - dec(reference latents), so whatever the codec loses of the
        anchor (texture) cancels and a model predicting "no change" returns the anchor exactly:
        frame K, or ``base`` (3, F, H', W'), the motion composite at the output size. With
        ``out_hw`` the change is resized (bilinear) and added at that size, so a forecast at the
        camera resolution keeps frame K's full detail."""
        hw = tuple(out_hw) if out_hw is not None else (self.cfg.height, self.cfg.width)
        ref = self.codec.decode(inputs.reference.to(self.device))[0, :, k + 1:]
        change = resize_video((decoded - ref).float(), hw)  # a new tensor: summed in place
        held = base if base is not None else frames_to_tensor(frame_k[None], hw)  # (3, 1 or F, H', W')
        return change.add_(held.to(change.device)).clamp_(-1.0, 1.0)  # held + change, one copy

    @torch.no_grad()
    def motion_frames(self, window, k: int, model_frames: torch.Tensor | None, forecasts: dict | None = None,
                      num_frames: int | None = None) -> torch.Tensor:
        """The motion layer's output (3, F, H, W) at the size of ``model_frames`` (the
        transformer's anchored frames, blended in away from the hands; None: the motion forecast
        alone, F = ``num_frames`` at the size ``forecasts["hw"]``). ``forecasts``: a dict kept
        across the samples of one window, so the hands' and the camera's forecast (the same for
        every sample) is made once per size."""
        from .anchoring import composite

        forecasts = {} if forecasts is None else forecasts
        hw = tuple(model_frames.shape[-2:]) if model_frames is not None else tuple(forecasts["hw"])
        fc = self._forecast(window, k, hw, forecasts)
        n = model_frames.shape[1] if model_frames is not None else int(num_frames)
        return composite(self.active_motion_layer, fc, k, n, model_frames)

    def _forecast(self, window, k: int, hw: tuple[int, int], forecasts: dict):
        """The active motion layer's forecast at ``hw`` (cached in ``forecasts`` per size; a
        forecast at another size lends its size-independent moves)."""
        from .anchoring import motion_forecast

        if hw not in forecasts:
            like = next((v for key, v in forecasts.items() if key != "hw"), None)
            forecasts[hw] = motion_forecast(self.active_motion_layer, window, k, hw, like=like)
        return forecasts[hw]

    def _held_frames(self, window, k: int, hw: tuple[int, int]) -> torch.Tensor:
        n = self.builder.num_frames - k - 1
        return frames_to_tensor(np.asarray(window.frames)[k][None], hw).expand(-1, n, -1, -1)

    def _without_transformer(self, window, k: int, hw: tuple[int, int]) -> Prediction:
        """world_model 'held' or 'motion': frame K repeated, or the motion forecast alone."""
        start = time.perf_counter()
        if self.world_model == "held":
            video = self._held_frames(window, k, hw)
        else:
            video = self.motion_frames(window, k, None, {"hw": hw}, self.builder.num_frames - k - 1)
        total = time.perf_counter() - start
        return Prediction(frames=to_uint8(video), timings={self.world_model: total, "total": total},
                          observed_k=k, prompt=prompt_for_task(getattr(window, "task", "")),
                          world_model=self.world_model)

    def _output_frames(self, window, k: int, inputs, latents: torch.Tensor, anchor, forecasts: dict,
                       out_hw, times: dict) -> list[torch.Tensor]:
        """Each sample's latents -> (3, F, H', W') frames in [-1, 1]: the anchor (the motion
        composite at the output size, else frame K) plus the decoded change, then, for a
        'held'-anchored checkpoint with a motion layer, that layer's composition."""
        model_hw = (self.cfg.height, self.cfg.width)
        t = time.perf_counter()
        decoded = self.codec.decode(latents.to(self.device))[:, :, k + 1:]  # (S, 3, F, H, W) in [-1, 1]
        if anchor is not None:
            hw = tuple(out_hw) if out_hw is not None else model_hw
            base = anchor.frames if hw == model_hw else self.motion_frames(
                window, k, None, {**forecasts, "hw": hw}, decoded.shape[2])
            samples = [self.anchored_frames(video, inputs, None, k, out_hw, base=base).float().cpu()
                       for video in decoded]
        else:
            samples = []
            for video in decoded:
                if self.builder.anchored:
                    video = self.anchored_frames(video, inputs, np.asarray(window.frames)[k], k, out_hw)
                samples.append(video.float().cpu())
        times["decode"] = time.perf_counter() - t
        if self.use_motion and anchor is None:
            t = time.perf_counter()
            samples = [self.motion_frames(window, k, video, forecasts) for video in samples]
            times["motion"] = time.perf_counter() - t
        return samples

    @torch.no_grad()
    def predict(self, window, observed_k: int | None = None,
                generator: torch.Generator | None = None, cancel=None,
                out_hw: tuple[int, int] | None = None, num_samples: int = 1) -> Prediction:
        """Predict the frames after the window's last frame K (default ``sampler.observed_k``).

        ``cancel`` (a ``threading.Event``) stops sampling between steps with
        ``dtwm_model.inference.sampler.SamplingCancelled``. ``out_hw``: the size of the returned frames
        for an anchored model (frame K at that size plus the upsampled change; default the
        model resolution); other models always return the model resolution. ``num_samples``
        S > 1 draws S samples from different noise in one batched forward per step
        (``Prediction.samples``)."""
        k = self.cfg.sampler.observed_k if observed_k is None else int(observed_k)
        model_hw = (self.cfg.height, self.cfg.width)
        if self.world_model != "full":
            return self._without_transformer(window, k, tuple(out_hw) if out_hw is not None else model_hw)
        times: dict[str, float] = {}
        start = time.perf_counter()
        t = time.perf_counter()
        anchor, forecasts = None, {}
        if self.anchor == "motion":
            from .anchoring import motion_anchor

            anchor, forecasts[model_hw] = motion_anchor(self.active_motion_layer, window, k, model_hw,
                                                        self.builder.num_frames - k - 1)
            times["motion"] = time.perf_counter() - t
        inputs = self.builder.window_inputs(window, k, anchor).to(self.device)
        prompt = inputs.prompts[0]
        _sync(self.device)
        times["inputs"] = time.perf_counter() - t
        t = time.perf_counter()
        pos, neg = self.prompt_embeddings(prompt)
        times["text"] = time.perf_counter() - t
        n = int(num_samples)
        batch = inputs if n == 1 else type(inputs).cat([inputs] * n)  # noise differs per row
        out = self.sampler(self.model, batch, pos.repeat(n, 1, 1),
                           None if neg is None else neg.repeat(n, 1, 1), generator=generator, cancel=cancel)
        _sync(self.device)
        times.update(out.timings)
        samples = [to_uint8(video) for video in
                   self._output_frames(window, k, inputs, out.latents, anchor, forecasts, out_hw, times)]
        times["total"] = time.perf_counter() - start
        return Prediction(frames=samples[0], timings=times, observed_k=k, prompt=prompt,
                          latents=out.latents[0].float().cpu(),
                          samples=np.stack(samples) if n > 1 else None)

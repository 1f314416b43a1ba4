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
checkpoint has one).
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

from .motion import MotionLayer, camera_forecast, hand_masks, has_motion, layered_frames, measure_grey, phase_shifts
from .motion import grey as grey_of
from .sampler import DTWMSampler

__all__ = ["Predictor", "Prediction", "prompt_for_task"]

_OVERRIDES = ({f.name for f in dataclasses.fields(SamplerConfig)} - {"negative_prompt", "shift", "observed_k"}
              | {"weights", "motion"})
WEIGHTS = ("teacher", "student")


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
        self.use_motion = False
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
        return self.motion_layer.cfg.camera_context if self.use_motion else 0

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
        if "motion" in overrides:
            use = bool(overrides.pop("motion"))
            if use and self.motion_layer is None:
                raise ValueError("motion=True: this checkpoint has no motion layer (motion.safetensors; "
                                 "make one with `dtwm train-motion`)")
            self.use_motion = use
        self.cfg.sampler = dataclasses.replace(self.cfg.sampler, **overrides)
        self.sampler = self._make_sampler()
        self.apply_sampler_settings()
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
        return predictor.configure(**overrides) if overrides else predictor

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

    def anchored_frames(self, decoded: torch.Tensor, inputs, frame_k: np.ndarray, k: int,
                        out_hw: tuple[int, int] | None = None) -> torch.Tensor:
        """Pixel anchoring: frame K plus the decoded change, (3, F, H', W') in [-1, 1].

        The change is dec(x0) - dec(anchor latents), so whatever the codec loses of frame K
        (texture) cancels and a model predicting "no change" returns frame K exactly. With
        ``out_hw`` the change is resized (bilinear) and added to frame K at that size, so a
        forecast at the camera resolution keeps frame K's full detail."""
        hw = tuple(out_hw) if out_hw is not None else (self.cfg.height, self.cfg.width)
        base = self.codec.decode(inputs.reference.to(self.device))[0, :, k + 1:]
        change = (decoded - base).float()
        change = resize_video(change, hw)
        held = frames_to_tensor(frame_k[None], hw).to(change.device)  # (3, 1, H', W')
        return (held + change).clamp(-1.0, 1.0)

    @torch.no_grad()
    def motion_frames(self, window, k: int, model_frames: torch.Tensor, forecasts: dict | None = None
                      ) -> torch.Tensor:
        """The motion layer's output (3, F, H, W) at the size of ``model_frames`` (the
        transformer's anchored frames, blended in away from the hands). ``forecasts``: a dict
        kept across the samples of one window, so the hands' and the camera's forecast (the
        same for every sample) is made once."""

        hw = tuple(model_frames.shape[-2:])
        forecasts = {} if forecasts is None else forecasts
        if hw not in forecasts:
            forecasts[hw] = self._motion_forecast(window, k, hw)
        video, masks, hands, camera, spread = forecasts[hw]
        cfg = self.motion_layer.cfg
        pick = torch.clamp(torch.arange(model_frames.shape[1]), max=cfg.horizon - 1)  # beyond: the last
        return layered_frames(video, k, masks, hands[:, pick], camera[pick], spread[pick], cfg,
                              model_frames)

    def _motion_forecast(self, window, k: int, hw: tuple[int, int]):
        """(observed frames at ``hw``, hand masks at K, hand shifts (2, horizon, 2), camera
        shifts and spread (horizon, 2)) of one window."""
        from dtwm_data.motion_features import hand_features, hand_tracks


        layer, cfg = self.motion_layer, self.motion_layer.cfg
        video = frames_to_tensor(np.asarray(window.frames)[: k + 1], hw)  # (3, K+1, H, W)
        cen, ok = hand_tracks(np.asarray(window.joints)[: k + 1], np.asarray(window.joints_valid)[: k + 1])
        hands = torch.zeros(2, cfg.horizon, 2)
        if k >= cfg.history - 1:  # fewer observed frames than the head reads: hands held
            for h in range(2):
                if ok[k, h]:
                    x = hand_features(cen, ok, np.asarray(window.joints), np.asarray(window.pressure),
                                      k, h, cfg.history, cfg.touch)
                    hands[h] = layer.hands.move(torch.from_numpy(x)[None])[0]
        forecast = camera_forecast(layer, self._past_shifts(window, k, video))
        camera, spread = forecast if forecast is not None else (torch.zeros(cfg.horizon, 2),) * 2
        return video, hand_masks(video[:, k], cen[k], ok[k], cfg), hands, camera, spread

    def _past_shifts(self, window, k: int, video: torch.Tensor) -> torch.Tensor:
        """(P, 2) shift of each frame before K relative to K, oldest first: the window's
        ``context`` (when it has one) and frames 0..K-1, measured at the layer's size.
        ``video``: frames 0..K already at the predicted size (3, K+1, H, W)."""
        cfg = self.motion_layer.cfg
        hw = tuple(video.shape[-2:])
        # a layer measuring at the predicted size (camera_measure_rows 0) reads the frames
        # already resized for the composition instead of resizing them again
        grey = (measure_grey(np.asarray(window.frames)[: k + 1], cfg, hw) if cfg.camera_measure_rows
                else grey_of(video))
        context = getattr(window, "context", None)
        if context is not None and cfg.camera_context:  # grey each part: no copy of full frames
            grey = torch.cat([measure_grey(context[-cfg.camera_context:], cfg, hw), grey])
        want = min(len(grey) - 1, cfg.camera_past + cfg.camera_context)
        return phase_shifts(grey[len(grey) - 1 - want:], want, range(want))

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
        times: dict[str, float] = {}
        start = time.perf_counter()
        t = time.perf_counter()
        inputs = self.builder.window_inputs(window, k).to(self.device)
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
        t = time.perf_counter()
        decoded = self.codec.decode(out.latents.to(self.device))[:, :, k + 1:]  # (S, 3, F, H, W) in [-1, 1]
        samples = []
        for video in decoded:
            if self.builder.anchored:
                video = self.anchored_frames(video, inputs, np.asarray(window.frames)[k], k, out_hw)
            samples.append(video.float().cpu())
        times["decode"] = time.perf_counter() - t
        if self.use_motion:
            t = time.perf_counter()
            forecasts: dict = {}
            samples = [self.motion_frames(window, k, video, forecasts) for video in samples]
            times["motion"] = time.perf_counter() - t
        samples = [to_uint8(video) for video in samples]
        times["total"] = time.perf_counter() - start
        return Prediction(frames=samples[0], timings=times, observed_k=k, prompt=prompt,
                          latents=out.latents[0].float().cpu(),
                          samples=np.stack(samples) if n > 1 else None)

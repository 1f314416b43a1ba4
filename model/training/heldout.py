"""The held-out check against "hold frame K": run during training and to pick the sampler mode.

``HeldOutCheck(samples)`` predicts each held-out clip from its first K + 1 frames with the
model being trained (``Predictor`` around it, so the path is the node's), in each sampler mode
-- ``mean``: one Euler step from sigma 1, which lands on the model's x0 estimate, the
conditional mean; ``sampled``: ``sampled_steps`` steps -- and scores the 36 predicted frames
at the model resolution against the ground truth, next to the held frame K (the trivial
forecast) on the same clips; ``codec_round_trip`` is the same comparison for the codec alone
(the ceiling of anything decoded through it). ``Trainer`` writes the result into ``training_log.jsonl`` every
``TrainConfig.eval_every`` steps; ``best_mode`` picks the mode the checkpoint ships with.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import torch

from dtwm_data import keys
from dtwm_model.inference.predictor import Predictor
from dtwm_model.network.inputs import frames_to_tensor, to_uint8

__all__ = ["HeldOutCheck", "best_mode", "codec_round_trip", "mean_psnr", "model_resolution_truth"]


def model_resolution_truth(sample, hw: tuple[int, int], observed_k: int) -> tuple[np.ndarray, np.ndarray]:
    """(ground truth K+1.., held frame K repeated), uint8 at the model resolution, resized the
    way the input builder resizes observed frames."""
    video = to_uint8(frames_to_tensor(np.asarray(sample.video), hw))
    truth = video[observed_k + 1:]
    return truth, np.repeat(video[observed_k:observed_k + 1], len(truth), axis=0)


@dataclass
class HeldOutCheck:
    """Scores held-out ``samples`` (ClipSamples with video) per sampler mode."""

    samples: list
    observed_k: int = keys.OBSERVED_K
    sampled_steps: int = 20
    """Denoising steps of the ``sampled`` mode."""
    motion_layer: object = None
    """The motion layer a motion-anchored model predicts on top of (``ModelConfig.anchor``)."""

    @property
    def modes(self) -> dict[str, int]:
        return {"mean": 1, "sampled": self.sampled_steps}

    @torch.no_grad()
    def __call__(self, cfg, model, codec, text, stats) -> dict:
        """{mode: {psnr, ssim, held_psnr, held_ssim, steps}} means over the clips, plus n."""
        from dtwm_data.clip_window import window_from_clip
        from dtwm_data.pixel_metrics import ssim_frames


        was_training = model.training
        model.eval()
        try:
            predictor = Predictor(copy.copy(cfg), model, codec, text, stats,
                                  device=next(model.parameters()).device)
            if self.motion_layer is not None:
                predictor.motion_layer, predictor.use_motion = self.motion_layer, True
            hw = (cfg.height, cfg.width)
            truth = [model_resolution_truth(s, hw, self.observed_k) for s in self.samples]
            held = [(mean_psnr(h, g), np.mean(ssim_frames(h, g))) for g, h in truth]
            out: dict = {"n": len(self.samples)}
            for mode, steps in self.modes.items():
                predictor.configure(num_inference_steps=steps)
                scores = []
                for s, (gt, _) in zip(self.samples, truth):
                    pred = predictor.predict(window_from_clip(s, self.observed_k), self.observed_k).frames
                    scores.append((mean_psnr(pred, gt), np.mean(ssim_frames(pred, gt))))
                a, b = np.asarray(scores, float), np.asarray(held, float)
                out[mode] = {"steps": steps, "psnr": round(float(a[:, 0].mean()), 3),
                             "ssim": round(float(a[:, 1].mean()), 4),
                             "held_psnr": round(float(b[:, 0].mean()), 3),
                             "held_ssim": round(float(b[:, 1].mean()), 4)}
            return out
        finally:
            model.train(was_training)


@torch.no_grad()
def codec_round_trip(codec, sample, hw: tuple[int, int], observed_k: int = keys.OBSERVED_K) -> dict[str, float]:
    """The codec's ceiling on one clip: PSNR / SSIM of encode -> decode of the whole clip and of
    the held frame K, on frames K+1.. at the model resolution ``hw``."""
    from dtwm_data.pixel_metrics import ssim_frames


    truth, held = model_resolution_truth(sample, hw, observed_k)
    device = next(iter(codec.buffers()), torch.empty(0)).device
    video = frames_to_tensor(np.asarray(sample.video), hw)[None].to(device)
    trip = to_uint8(codec.decode(codec.encode(video))[0].cpu())[observed_k + 1:]
    return {"round_trip_psnr": mean_psnr(trip, truth), "round_trip_ssim": float(np.mean(ssim_frames(trip, truth))),
            "held_psnr": mean_psnr(held, truth), "held_ssim": float(np.mean(ssim_frames(held, truth)))}


def mean_psnr(pred: np.ndarray, gt: np.ndarray) -> float:
    """Mean per-frame PSNR over the frames that differ (identical frames are +inf)."""
    from dtwm_data.pixel_metrics import psnr_frames

    p = psnr_frames(pred, gt)
    return float(np.mean(p[np.isfinite(p)])) if np.isfinite(p).any() else float("inf")


def best_mode(result: dict) -> str:
    """The mode with the higher PSNR margin over the held frame (SSIM breaks a tie)."""
    modes = [m for m in result if isinstance(result[m], dict)]
    return max(modes, key=lambda m: (result[m]["psnr"], result[m]["ssim"]))

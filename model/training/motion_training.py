"""Fitting the motion layer (``dtwm_model.inference.motion``) of a checkpoint.

* The hand head learns from hand-track windows (``dtwm_data.motion_features.hand_windows``) of
  a corpus's episodes: squared error of the displacement, so under doubt it predicts the mean
  (a small move, which costs little) rather than a confident wrong one. One tenth of the
  episodes is held out and the fit reports its error against predicting no motion. With
  ``MotionConfig.spread`` a second MLP then learns, with the mean frozen, the variance of the
  mean's errors (Gaussian likelihood), which the confidence gate reads; the held-out figures
  say how well calibrated it is.
* The camera forecast is a ridge regression from the observed frames' global shifts to the
  future ones, on windows measured in the training clips (every frame phase-correlated with
  the window's frame K, as at prediction), one map per past length (the window's 12 frames,
  and with ``camera_context`` a longer past the node keeps); its residual spread per horizon
  is kept for the blur, and every tenth episode is held out for the reported error.
* The vision-only twin (``motion_vision.*``): the same hand head fitted without the glove, on
  the same windows, sharing the camera forecast; ``tactile_scale=0`` predicts with it, so no
  touch enters the prediction anywhere (``fit_vision_twin``; ``train_motion`` fits both).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch

from dtwm_model.checkpoint import MOTION_CONFIG
from dtwm_model.inference.motion import (
    SPREAD_UNIT,
    MotionConfig,
    MotionLayer,
    measure_grey,
    phase_spectra,
    repair_outliers,
    shifts_from_spectra,
)

MOTION_SEED_OFFSET = 5000
"""A video-free synthetic motion corpus uses seed MOTION_SEED_OFFSET + seed (the default's training
corpus uses the seed itself, its held-out checks 1 and 1000 + seed)."""


def synthetic_motion_corpus(root: Path, episodes: int, seed: int) -> Path:
    """Write ``episodes`` video-free synthetic episodes (joints and glove streams) to ``root``."""
    from dtwm_data.synth import SynthConfig, synthesize_corpus

    synthesize_corpus(root, config=SynthConfig(episodes=episodes, seed=MOTION_SEED_OFFSET + seed,
                                               video=False), overwrite=True)
    return root


def _split(n: int, seed: int, share: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    order = np.random.default_rng(seed).permutation(n)
    cut = max(1, int(round(n * share))) if n > 1 else 0
    return order[cut:], order[:cut]


def fit_hand_head(layer: MotionLayer, streams: list, steps: int = 4000, seed: int = 0,
                  batch: int = 512, lr: float = 1e-3, log=print) -> dict:
    """Train ``layer.hands`` on ``streams`` (one per episode); returns held-out figures."""
    from dtwm_data.motion_features import hand_windows

    cfg = layer.cfg
    train_idx, val_idx = _split(len(streams), seed)
    x, y, m = hand_windows([streams[i] for i in train_idx], cfg.history, cfg.horizon, cfg.touch)
    x, y, m = torch.from_numpy(x), torch.from_numpy(y), torch.from_numpy(m).float()[..., None]
    head = layer.hands
    head.mean.copy_(x.mean(0))
    head.std.copy_(x.std(0) + 1e-3)
    def loss(idx):
        err = ((head(x[idx]) - y[idx]) * 10.0) ** 2 * m[idx]  # x10: errors near 1, not 0.01
        return err.sum() / m[idx].sum().clamp_min(1.0)

    torch.manual_seed(seed)
    head.train()
    t0 = time.perf_counter()
    _minimise(head.net, loss, len(x), steps, batch, lr, "hand head", log)
    head.eval()
    if head.spread_net is not None:
        fit_spread(head, x, y, m[..., 0], steps=steps, seed=seed, batch=batch, lr=lr, log=log)
    figures = {"train_windows": int(len(x)), "train_episodes": int(len(train_idx)),
               "steps": steps, "seconds": round(time.perf_counter() - t0, 1)}
    if len(val_idx):
        xv, yv, mv = hand_windows([streams[i] for i in val_idx], cfg.history, cfg.horizon, cfg.touch,
                                  stride=12)
        xv, yv, mv = torch.from_numpy(xv), torch.from_numpy(yv), torch.from_numpy(mv).float()[..., None]
        with torch.no_grad():
            pred = head(xv)
        px = 1.0 / mv.sum().clamp_min(1.0)
        figures.update(heldout_windows=int(len(xv)), heldout_episodes=int(len(val_idx)),
                       heldout_mse_no_motion=float((yv ** 2 * mv).sum() * px),
                       heldout_mse=float(((pred - yv) ** 2 * mv).sum() * px))
        if head.spread_net is not None:
            figures.update(spread_calibration(head, xv, yv, mv[..., 0]))
    return figures


def _residual2(head, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """(N, horizon) squared error of the frozen mean, in SPREAD_UNIT^2."""
    with torch.no_grad():
        return ((head(x) - y) ** 2).sum(-1) / SPREAD_UNIT ** 2


def fit_spread(head, x: torch.Tensor, y: torch.Tensor, m: torch.Tensor, steps: int, seed: int,
               batch: int, lr: float, log=print) -> None:
    """Fit ``head.spread_net`` with the mean frozen: Gaussian negative log likelihood of the
    mean's 2-D errors (N, horizon) under an isotropic variance per predicted frame."""
    r2 = _residual2(head, x, y)

    def nll(idx):
        lv = head.log_variance(x[idx])
        # isotropic 2-D Gaussian: -log p = log sigma^2 + |e|^2 / (2 sigma^2) + const
        return ((lv + r2[idx] / (2 * lv.exp())) * m[idx]).sum() / m[idx].sum().clamp_min(1.0)

    torch.manual_seed(seed + 1)
    head.spread_net.train()
    _minimise(head.spread_net, nll, len(x), steps, batch, lr, "spread head", log)
    head.spread_net.eval()


def _minimise(net: torch.nn.Module, loss_of, n: int, steps: int, batch: int, lr: float,
              label: str, log) -> None:
    """AdamW with a cosine schedule on ``loss_of(idx)`` of random batches of ``n`` windows."""
    opt = torch.optim.AdamW(net.parameters(), lr, weight_decay=0.01)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, max(steps, 1))
    for step in range(steps):
        loss = loss_of(torch.randint(0, n, (min(batch, n),)))
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        if log and (step % 1000 == 0 or step == steps - 1):
            log(f"{label} step {step}: loss {loss.item():.4f}")


def spread_calibration(head, x: torch.Tensor, y: torch.Tensor, m: torch.Tensor) -> dict:
    """Held-out check of the spread: the share of errors inside the predicted 1-sigma disc
    (1 - e^-1/2 = 0.393 for a calibrated 2-D Gaussian) and the squared error of the windows the
    head is most and least sure of (lowest and highest quarter of predicted spread)."""
    r2 = _residual2(head, x, y)
    with torch.no_grad():
        var = head.log_variance(x).exp()
    keep = m > 0
    v, e = var[keep], r2[keep]
    inside = float((e < v).float().mean())
    lo, hi = torch.quantile(v, 0.25), torch.quantile(v, 0.75)
    unit = SPREAD_UNIT ** 2
    return {"heldout_inside_1sigma": inside, "heldout_inside_1sigma_calibrated": 0.3935,
            "heldout_mse_surest_quarter": float(e[v <= lo].mean() * unit),
            "heldout_mse_least_sure_quarter": float(e[v >= hi].mean() * unit)}


def camera_windows(store, cfg: MotionConfig, stride: int = 6, max_episodes: int | None = None
                   ) -> dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Measured camera windows of a clip store, per past length P of ``layer.camera``: per
    episode (its consecutive clips joined) and every ``stride``-th frame K, the global shift of
    frames K-P .. K-1 (past) and K+1 .. K+horizon (future) relative to frame K, normalised, each
    axis a row: {P: (past (2 N, P), future (2 N, horizon), episode index (2 N,))}. Measured at
    ``cfg.camera_measure_rows`` and repaired, as at prediction (relative to frame K, not chained:
    chained steps drift). A window with a shift beyond ``cfg.camera_max_shift`` is dropped (a failed
    measurement); a long one is dropped on its own, so its last camera_past shifts may still
    serve the short map."""
    from dtwm_data.splits import episodes_from_manifest

    lengths = cfg.camera_lengths
    rows: dict[int, tuple[list, list, list]] = {p: ([], [], []) for p in lengths}
    n = cfg.horizon
    for e, ep in enumerate(episodes_from_manifest(store.manifest)[:max_episodes]):  # clips in order
        video = np.concatenate([np.asarray(store.read_video(cid)) for cid in ep.clip_ids])
        g = measure_grey(video, cfg, (video.shape[1] // 2, video.shape[2] // 2))
        spec = phase_spectra(g)  # once per episode: every window correlates against its own K
        for k in range(cfg.camera_past, len(g) - n, stride):
            p_max = max(p for p in lengths if p <= k)
            others = [j for j in range(k - p_max, k + n + 1) if j != k]
            shifts = repair_outliers(shifts_from_spectra(spec, tuple(g.shape[-2:]), k, others), p_max,
                                     cfg.camera_repair).numpy()
            for p in (p for p in lengths if p <= p_max):
                window = shifts[p_max - p:]
                if np.abs(window).max() > cfg.camera_max_shift:
                    continue  # a failed measurement somewhere in the window
                past, fut, group = rows[p]
                past += [window[:p, 0], window[:p, 1]]
                fut += [window[p:, 0], window[p:, 1]]
                group += [e, e]
    if not rows[cfg.camera_past][0]:
        raise ValueError("no camera window: every episode is shorter than camera_past + horizon + 1")
    return {p: tuple(np.asarray(a) for a in r) for p, r in rows.items() if r[0]}


def fit_camera(layer: MotionLayer, windows: dict, ridge: float = 1e-3) -> dict:
    """Ridge fit of each of ``layer.camera``'s maps (one per past length, shared by both axes) on
    measured windows, every tenth episode held out; returns the figures per past length."""
    figures = {}
    for p in layer.camera.lengths:
        if p not in windows:
            raise ValueError(f"no camera window with {p} past frames: episodes too short for camera_context")
        x, y, group = windows[p]
        held = group % 10 == 9
        fit = ~held if held.any() and (~held).any() else np.ones_like(held)
        scale = max(float(np.mean(x[fit] ** 2)), 1e-12)  # the ridge in the data's own units
        w = np.linalg.solve(x[fit].T @ x[fit] + ridge * scale * fit.sum() * np.eye(p), x[fit].T @ y[fit])
        resid = (x[fit] @ w - y[fit]).reshape(-1, 2, y.shape[1])  # rows alternate dy, dx
        weight, spread = layer.camera.maps(p)
        weight.copy_(torch.from_numpy(w).float())
        spread.copy_(torch.from_numpy(np.sqrt((resid ** 2).mean(0)).T.copy()).float())
        figures[str(p)] = {"windows": int(fit.sum() // 2), "mse_no_motion": float((y[fit] ** 2).mean()),
                           "mse": float((resid ** 2).mean()), "heldout_windows": int(held.sum() // 2)}
        if held.any():
            figures[str(p)].update(heldout_mse=float(((x[held] @ w - y[held]) ** 2).mean()),
                                   heldout_mse_no_motion=float((y[held] ** 2).mean()))
    return figures


def camera_summary(figures: dict) -> str:
    """One line of ``fit_camera``'s figures: each map's held-out error against no motion."""
    return "; ".join(f"{c.get('heldout_mse', c['mse']):.3e} vs {c.get('heldout_mse_no_motion', c['mse_no_motion']):.3e}"
                     f" from {p} past frames" for p, c in figures.items())


def train_motion(folder: str | Path, corpus: str | Path, clips: str | Path,
                 cfg: MotionConfig | None = None, steps: int = 4000, seed: int = 0, log=print,
                 corpus_label: str | None = None, vision_twin: bool = True) -> dict:
    """Fit a motion layer (hands from ``corpus``'s episodes, camera from ``clips``) and save it
    into the checkpoint ``folder``; returns the figures also stored in ``motion.json``. With
    ``vision_twin`` (and a layer that reads the glove) its vision-only twin too."""
    from dtwm_data.clips import ClipStore
    from dtwm_data.motion_features import corpus_streams, feature_size

    cfg = cfg or MotionConfig()
    layer = MotionLayer(cfg, feature_size(cfg.history, cfg.touch))
    t0 = time.perf_counter()
    streams = corpus_streams(corpus)
    if not streams:
        raise ValueError(f"{corpus}: no episode to train the hand head on")
    hands = fit_hand_head(layer, streams, steps=steps, seed=seed, log=log)
    camera = fit_camera(layer, camera_windows(ClipStore(clips), cfg))
    figures = {"hands": hands, "camera": camera, "corpus": corpus_label or str(corpus), "clips": str(clips),
               "seed": seed, "seconds": round(time.perf_counter() - t0, 1)}
    if log:
        log(f"motion layer: hand head held-out MSE {hands.get('heldout_mse', float('nan')):.3e} vs "
            f"{hands.get('heldout_mse_no_motion', float('nan')):.3e} without motion; camera held-out MSE "
            f"{camera_summary(camera)}")
    layer.save(folder, {"figures": figures})
    if vision_twin and cfg.touch:
        figures["vision_twin"] = _fit_twin(layer, streams, folder, steps, seed, log, figures["corpus"])
    return figures


def _fit_twin(layer: MotionLayer, streams: list, folder, steps: int, seed: int, log, corpus: str) -> dict:
    import dataclasses

    from dtwm_data.motion_features import feature_size

    cfg = dataclasses.replace(layer.cfg, touch=False)
    twin = MotionLayer(cfg, feature_size(cfg.history, False))
    twin.camera.load_state_dict(layer.camera.state_dict())  # the camera reads no glove: shared
    t0 = time.perf_counter()
    hands = fit_hand_head(twin, streams, steps=steps, seed=seed, log=log)
    figures = {"hands": hands, "corpus": corpus, "seed": seed, "seconds": round(time.perf_counter() - t0, 1)}
    if log:
        log(f"vision-only twin: hand head held-out MSE {hands.get('heldout_mse', float('nan')):.3e}")
    twin.save(folder, {"figures": figures, "twin_of": "motion.json"}, twin=True)
    return figures


def fit_vision_twin(folder: str | Path, corpus: str | Path, steps: int = 4000, seed: int = 0, log=print,
                    corpus_label: str | None = None) -> dict:
    """Fit only the vision-only twin of ``folder``'s motion layer (its hand head without the
    glove, its camera forecast shared) on ``corpus``'s episodes; returns its figures."""
    from dtwm_data.motion_features import corpus_streams

    layer = MotionLayer.load(folder)
    if not layer.cfg.touch:
        raise ValueError(f"{folder}: its motion layer already reads no glove; it needs no twin")
    streams = corpus_streams(corpus)
    if not streams:
        raise ValueError(f"{corpus}: no episode to train the hand head on")
    return _fit_twin(layer, streams, folder, steps, seed, log, corpus_label or str(corpus))


def refit_camera(folder: str | Path, clips: str | Path, log=print, **camera) -> dict:
    """Refit only the camera forecast of ``folder``'s motion layer on ``clips``, keeping its hand
    head; ``camera`` overrides camera fields of its config (``camera_context``,
    ``camera_measure_rows``, ...). Returns and stores the new camera figures."""
    import dataclasses
    import json

    from dtwm_data.clips import ClipStore


    old = MotionLayer.load(folder)
    unknown = sorted(k for k in camera if not k.startswith("camera_"))
    if unknown:
        raise TypeError(f"refit_camera changes camera settings only, not {unknown}")
    layer = MotionLayer(dataclasses.replace(old.cfg, **camera), old.num_features)
    layer.hands.load_state_dict(old.hands.state_dict())
    t0 = time.perf_counter()
    figures = fit_camera(layer, camera_windows(ClipStore(clips), layer.cfg))
    doc = json.loads((Path(folder) / MOTION_CONFIG).read_text())
    meta = {k: v for k, v in doc.items() if k not in ("config", "num_features")}
    meta.setdefault("figures", {}).update(camera=figures, camera_clips=str(clips),
                                          camera_seconds=round(time.perf_counter() - t0, 1))
    layer.save(folder, meta)
    if log:
        log(f"camera forecast refitted: held-out MSE {camera_summary(figures)}")
    return figures


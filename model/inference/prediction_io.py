"""A clip's prediction written to disk, the files ``dtwm predict`` leaves per clip.

Under ``<out>/<clip id with '/' -> '__'>/``: ``predicted_frames.npz`` (the predicted frames,
lossless), ``predicted.mp4`` (the same, lossy), ``clip.mp4`` (observed then predicted, at the
size of the predicted frames), ``contact_sheet.png`` (observed | predicted | ground truth with
both hands' pressure grids) and ``prediction.json`` (prompt, timings, size, MSE / PSNR against
the ground truth at that size).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["RAW_FILE", "predict_clip", "write_raw"]

RAW_FILE = "predicted_frames.npz"


def write_raw(path: Path, frames: np.ndarray, observed_k: int) -> None:
    """The predicted frames losslessly: npz with ``frames`` (F, H, W, 3) uint8 RGB and
    ``frame_index`` (F,) (clip frame numbers K+1..), for scoring with anyone's own code."""
    np.savez_compressed(path, frames=np.asarray(frames, dtype=np.uint8),
                        frame_index=np.arange(observed_k + 1, observed_k + 1 + len(frames)))


def predict_clip(predictor, store, clip_id: str, out: Path, observed_k: int, columns: int,
                 frames_size: str = "checkpoint") -> dict:
    """Predict one clip of ``store`` (a ``ClipStore``) with ``predictor`` and write its files
    under ``out``; returns the record of ``prediction.json``. ``frames_size``: a
    ``dtwm_data.frame_size`` spec ("camera" is the clip's own size)."""
    from dtwm_data.clip_window import window_from_clip
    from dtwm_data.contact_sheet import contact_sheet, write_png
    from dtwm_data.pixel_metrics import clip_mse_psnr
    from dtwm_data.video_io import resize_frames, write_video

    from .frames_size import output_hw

    sample = store.load(clip_id)
    out_hw = output_hw(predictor, frames_size, np.asarray(sample.video).shape[1:3])
    pred = predictor.predict(window_from_clip(sample, observed_k), observed_k, out_hw=out_hw)
    hw = pred.frames.shape[1:3]
    video = resize_frames(np.asarray(sample.video), hw)
    truth = video[observed_k + 1:]
    folder = out / clip_id.replace("/", "__")
    folder.mkdir(parents=True, exist_ok=True)
    write_video(folder / "predicted.mp4", pred.frames)
    write_raw(folder / RAW_FILE, pred.frames, observed_k)
    write_video(folder / "clip.mp4", np.concatenate([video[: observed_k + 1], pred.frames]))
    sheet = contact_sheet(video[: observed_k + 1], pred.frames, truth, np.asarray(sample.pressure),
                          np.asarray(sample.onhand, bool), observed_k, columns)
    write_png(folder / "contact_sheet.png", sheet)
    mse, db = clip_mse_psnr(pred.frames, truth)
    record = {"clip_id": clip_id, "prompt": pred.prompt, "observed_k": observed_k, "frames_hw": list(hw),
              "mse": mse, "psnr": db,
              "timings": pred.timings, "files": [RAW_FILE, "predicted.mp4", "clip.mp4", "contact_sheet.png"]}
    (folder / "prediction.json").write_text(json.dumps(record, indent=2) + "\n")
    return record

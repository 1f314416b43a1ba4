"""Predict-and-score loop behind ``dtwm eval``: resumable and sharded.

Each process takes every ``num_processes``-th clip of the split (starting at its index),
predicts it from its first 13 frames with a :class:`dtwm_model.inference.predictor.Predictor` (or any
object with ``predict(window) -> Prediction``), scores it and appends the row to its own shard
file ``<out>/shards/rank<i>.csv``. A clip already present in any shard is skipped, so a killed
run resumes where it stopped, with any number of processes. Each clip's noise seed is a stable
function of the base seed and the clip id, so a clip gets the same prediction whatever the
sharding. When all processes are done the main one merges the shards into ``<out>/scores.csv``.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
from tqdm import tqdm

from dtwm_data import keys
from dtwm_data.frame_size import frames_hw

from .io import CLIP_ERRORS, PredictedClip, ground_truth_from_sample, save_prediction
from .scores import ScoreTable, ScoreWriter, write_scores
from .scoring import ClipScorer

SHARD_DIR = "shards"
MERGED = "scores.csv"


@dataclass
class EvalJob:
    """What the rows of one evaluation are labelled with and how predictions are drawn."""

    model: str
    """Model name of the rows."""
    run: str = "1"
    """Run label of the rows."""
    split: str = ""
    """Split name of the rows."""
    seed: int = 0
    """Base noise seed; clip seeds derive from it and the clip id."""
    save_dir: Path | None = None
    """Where predictions are saved as ``<clip_id>.npz`` (None: not saved)."""
    frames_size: str = "checkpoint"
    """Size the frames are predicted at (``dtwm_data.frame_size``): by default the checkpoint's,
    as the node publishes; ``model`` scores the model resolution, upsampled by the scorer."""

    def __post_init__(self):
        if not self.model or not self.run:
            raise ValueError("EvalJob needs a model name and a run label")
        frames_hw(self.frames_size, (1, 1))  # a bad spec fails before any clip is predicted


def clip_seed(base: int, clip_id: str) -> int:
    """Stable per-clip noise seed (independent of sharding, order and Python's hash salt)."""
    return (int(base) * 1_000_003 + zlib.crc32(clip_id.encode())) % (2**63 - 1)


def shard(ids: Sequence[str], index: int, count: int) -> list[str]:
    """The clips of process ``index`` of ``count``: every count-th from ``index``."""
    if not 0 <= index < count:
        raise ValueError(f"process index {index} outside 0..{count - 1}")
    return list(ids[index::count])


def shard_path(out: Path, index: int) -> Path:
    return Path(out) / SHARD_DIR / f"rank{index}.csv"


def scored_keys(out: Path) -> set[tuple[str, str, str, str]]:
    """(clip, split, model, run) of every row in any shard of ``out``."""
    files = sorted((Path(out) / SHARD_DIR).glob("rank*.csv"))
    return ScoreTable.read(files).scored() if files else set()


def merge_shards(out: Path) -> Path:
    """Write ``<out>/scores.csv`` from all shard files (a re-scored clip keeps its last row)."""
    files = sorted((Path(out) / SHARD_DIR).glob("rank*.csv"))
    table = ScoreTable.read(files)
    path = Path(out) / MERGED
    write_scores(path, table.rows)
    return path


def _predict(predictor, sample, job: EvalJob):
    import torch

    from dtwm_data.clip_window import window_from_clip
    from dtwm_model.inference.frames_size import output_hw

    window = window_from_clip(sample)
    generator = torch.Generator().manual_seed(clip_seed(job.seed, sample.clip_id))
    out_hw = output_hw(predictor, job.frames_size, np.asarray(sample.video).shape[1:3])
    # only asked when a size is: a predictor that has one size need not take the argument
    sized = {} if out_hw is None else {"out_hw": out_hw}
    prediction = predictor.predict(window, generator=generator, **sized)
    first = int(getattr(prediction, "observed_k", keys.OBSERVED_K)) + 1
    return PredictedClip(sample.clip_id, prediction.frames, first)


def evaluate_clips(
    source,
    clip_ids: Sequence[str],
    predictor,
    scorer: ClipScorer,
    writer: ScoreWriter,
    job: EvalJob,
    progress: bool = True,
    position: int = 0,
) -> tuple[list[dict], dict[str, str]]:
    """Predict, score and write each clip; returns (rows written, {clip: reason} skipped).

    ``source`` provides ``sample(clip_id) -> ClipSample`` and an optional ``camera``
    (:class:`dtwm_eval.io.ClipCacheGroundTruth`).
    """
    rows, failed = [], {}
    cam = getattr(source, "camera", None)
    for cid in tqdm(clip_ids, desc=f"eval {job.model}/{job.run}", unit="clip", disable=not progress,
                    position=position):
        try:
            sample = source.sample(cid)
            pred = _predict(predictor, sample, job)
            if job.save_dir is not None:
                save_prediction(job.save_dir, cid, pred.frames, pred.first_frame)
            scores = scorer.score(pred, ground_truth_from_sample(sample, cam))
        except CLIP_ERRORS as e:  # a bad clip is reported, the split goes on
            failed[cid] = f"{type(e).__name__}: {e}"
            continue
        row = {**scorer.meta(cid, job.split, job.model, job.run), **scores}
        writer.write(row)
        rows.append(row)
    return rows, failed

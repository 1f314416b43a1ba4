"""``dtwm eval``: predict and score a split of a clip cache, sharded and resumable.

The clip cache comes from the synthetic corpus (``dtwm_data.synth``). One test drives the loop
with a stand-in predictor (fast: sharding, resume, merge); the other runs the real
``dtwm_model.inference.predictor.Predictor`` on a tiny random checkpoint (skipped only when that module
is missing). LPIPS uses a random AlexNet trunk throughout (``lpips_random_backbone``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pytest
from eval_factory import SPLIT, small_score_config

from dtwm_data import keys
from dtwm_eval import evaluate
from dtwm_eval.commands import eval as eval_cmd
from dtwm_eval.config import ScoreConfig
from dtwm_eval.io import ClipCacheGroundTruth, list_predictions
from dtwm_eval.scores import ScoreTable, ScoreWriter
from dtwm_eval.scoring import ClipScorer
from dtwm_ros.cli import main


@dataclass
class _Prediction:
    frames: np.ndarray
    observed_k: int = keys.OBSERVED_K


class CopyLastFrame:
    """Stands in for the predictor: repeats the last observed frame (a frozen future)."""

    def __init__(self):
        self.calls = 0

    def predict(self, window, generator=None):
        self.calls += 1
        return _Prediction(np.repeat(window.frames[-1:], keys.PREDICT_FRAMES, axis=0))


def test_shards_cover_the_split_once_and_seeds_are_stable():
    ids = [f"c{i}" for i in range(7)]
    parts = [evaluate.shard(ids, i, 3) for i in range(3)]
    assert sorted(sum(parts, [])) == ids and parts[0] == ["c0", "c3", "c6"]
    assert evaluate.clip_seed(0, "a/000") == evaluate.clip_seed(0, "a/000") != evaluate.clip_seed(1, "a/000")


def test_sharded_loop_resumes_and_merges(clip_cache, tmp_path, monkeypatch):
    root, ids = clip_cache
    source = ClipCacheGroundTruth(root / "cache")
    scorer = ClipScorer(ScoreConfig.from_dict(json.loads((root / "score.json").read_text())), None)
    job = evaluate.EvalJob(model="frozen", split=SPLIT, save_dir=tmp_path / "predictions")
    predictor = CopyLastFrame()
    for rank in range(2):  # two processes' worth of work, as accelerate would split it
        with ScoreWriter(evaluate.shard_path(tmp_path, rank), scorer.columns) as w:
            rows, failed = evaluate.evaluate_clips(source, evaluate.shard(ids, rank, 2), predictor, scorer, w,
                                                   job, progress=False)
            assert not failed
    merged = ScoreTable.read([evaluate.merge_shards(tmp_path)])
    assert sorted(r["clip_id"] for r in merged.rows) == ids and predictor.calls == 3
    assert list_predictions(tmp_path / "predictions") == sorted(ids)
    frozen = merged.rows[0]
    assert frozen["flow_mag_ratio"] < 0.5  # a frozen future has almost no motion

    # dtwm score on the saved predictions against the clip cache gives the very same rows
    again = tmp_path / "rescored.csv"
    assert main(["score", "--pred", str(tmp_path / "predictions"), "--gt", str(root / "cache"), "--split", SPLIT,
                 "--out", str(again), "--model", "frozen", "--no-lpips",
                 "--score-config", str(root / "score.json")]) == 0
    rescored = {r["clip_id"]: r for r in ScoreTable.read([again]).rows}
    for r in merged.rows:
        assert rescored[r["clip_id"]] == r

    # the command resumes: nothing left to predict, the predictor is never loaded
    monkeypatch.setattr(eval_cmd, "_load_predictor", lambda args, device: pytest.fail("loaded"))
    rc = main(["eval", "--checkpoint", "frozen", "--clips", str(root / "cache"), "--split", SPLIT,
               "--out", str(tmp_path), "--no-lpips", "--score-config", str(root / "score.json")])
    assert rc == 0


def test_eval_with_the_real_predictor(clip_cache, tiny_eval_checkpoint, tmp_path):
    pytest.importorskip("dtwm_model.inference.predictor", reason="the model's predictor is not available")
    from dtwm_model.network.pipeline_config import DTWMConfig

    root, ids = clip_cache
    cfg = DTWMConfig.tiny()
    out = tmp_path / "eval"
    score_config = small_score_config(tmp_path)  # the command, not the metrics, under test
    argv = ["eval", "--checkpoint", str(tiny_eval_checkpoint), "--clips", str(root / "cache"), "--split", SPLIT,
            "--out", str(out), "--model", "tiny", "--set", "num_inference_steps=2", "--limit", "2",
            "--prompt-cache", str(tmp_path / "prompts"), "--random-lpips-backbone", "--device", "cpu",
            "--score-config", str(score_config), "--save-predictions"]
    assert main(argv) == 0
    table = ScoreTable.read([out / "scores.csv"])
    assert sorted(r["clip_id"] for r in table.rows) == ids[:2]
    assert all(np.isfinite(r["lpips_random_backbone"]) and np.isfinite(r["psnr"]) for r in table.rows)
    # by default the frames are predicted at the size the checkpoint names, as the node publishes
    from dtwm_data.frame_size import parse_hw

    saved = np.load(out / "predictions" / f"{ids[0]}.npz")
    assert saved["frames"].shape == (keys.PREDICT_FRAMES, *parse_hw(cfg.sampler.publish_size), 3)
    assert int(saved["first_frame"]) == keys.OBSERVE_FRAMES
    assert json.loads((out / "scores.config.json").read_text())["frames_size"] == "checkpoint"
    assert main(argv) == 0  # resumed: the rows are not duplicated
    assert len(ScoreTable.read([out / "scores.csv"])) == 2

    def into(folder, *more):  # the same command into another folder
        return [str(folder) if a == str(out) else a for a in argv] + list(more)

    model_res = tmp_path / "eval_model"
    assert main(into(model_res, "--limit", "1", "--frames-size", "model")) == 0
    saved = np.load(model_res / "predictions" / f"{ids[0]}.npz")
    assert saved["frames"].shape == (keys.PREDICT_FRAMES, cfg.height, cfg.width, 3)
    with pytest.raises(SystemExit, match="--frames-size"):  # refused before the model loads
        main(into(tmp_path / "bad", "--frames-size", "big"))
    held = tmp_path / "eval_held"  # the world-model switch: frame K from the same checkpoint
    argv_held = [a for a in into(held, "--limit", "1", "--world-model", "held") if a not in ("--model", "tiny")]
    assert main(argv_held) == 0
    assert json.loads((held / "scores.config.json").read_text())["world_model"] == "held"
    (row,) = ScoreTable.read([held / "scores.csv"]).rows
    assert row["model"] == f"{tiny_eval_checkpoint.name}_held"
    saved = np.load(held / "predictions" / f"{ids[0]}.npz")["frames"]
    assert all(np.array_equal(f, saved[0]) for f in saved)  # every frame is frame K
    with pytest.raises(ValueError, match="no motion layer"):  # a checkpoint without one, named
        main(into(tmp_path / "motion", "--limit", "1", "--world-model", "motion"))


def test_the_held_frame_baseline_scores_frame_k_with_no_model(clip_cache, tmp_path):
    from dtwm_eval.baselines import HeldFrame

    root, ids = clip_cache
    source = ClipCacheGroundTruth(root / "cache")
    sample = source.sample(ids[0])
    from dtwm_data.clip_window import window_from_clip

    held = HeldFrame().predict(window_from_clip(sample))
    assert held.observed_k == keys.OBSERVED_K and len(held.frames) == keys.PREDICT_FRAMES
    assert (held.frames == np.asarray(sample.video[keys.OBSERVED_K])).all()
    small = HeldFrame().predict(window_from_clip(sample), out_hw=(48, 64))
    assert small.frames.shape == (keys.PREDICT_FRAMES, 48, 64, 3)
    assert abs(float(small.frames.mean()) - float(held.frames.mean())) < 2.0  # the same frame, smaller

    out = tmp_path / "held"
    assert main(["eval", "--baseline", "held_frame", "--clips", str(root / "cache"), "--split", SPLIT,
                 "--out", str(out), "--no-lpips", "--score-config", str(root / "score.json")]) == 0
    rows = {r["clip_id"]: r for r in ScoreTable.read([out / "scores.csv"]).rows}
    assert sorted(rows) == ids and {r["model"] for r in rows.values()} == {"held_frame"}
    scorer = ClipScorer(ScoreConfig.from_dict(json.loads((root / "score.json").read_text())), None)
    with ScoreWriter(tmp_path / "copy" / "rank0.csv", scorer.columns) as w:  # the stand-in's rows
        ref, _ = evaluate.evaluate_clips(source, ids, CopyLastFrame(), scorer, w,
                                         evaluate.EvalJob(model="held_frame", split=SPLIT), progress=False)
    for r in ref:
        assert rows[r["clip_id"]]["psnr"] == pytest.approx(r["psnr"], abs=1e-9)
        assert rows[r["clip_id"]]["hand_iou"] == pytest.approx(r["hand_iou"], abs=1e-9, nan_ok=True)
    assert json.loads((out / "scores.config.json").read_text())["baseline"] == "held_frame"
    with pytest.raises(SystemExit):  # a checkpoint and a baseline at once
        main(["eval", "--baseline", "held_frame", "--checkpoint", "default", "--clips", str(root / "cache"),
              "--split", SPLIT, "--out", str(out)])

"""``dtwm eval`` on 2 processes (``accelerate launch --multi_gpu --num_processes 2`` on CPU, gloo)
scores every clip once, with the very scores of a 1-process run."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from eval_factory import SPLIT, small_score_config
from ports import free_port

from dtwm_eval.scores import ScoreTable
from dtwm_ros.cli import main

pytestmark = pytest.mark.slow


def _argv(root, checkpoint, out, score_config):
    return ["eval", "--checkpoint", str(checkpoint), "--clips", str(root / "cache"), "--split", SPLIT,
            "--out", str(out), "--model", "tiny", "--set", "num_inference_steps=2",
            "--random-lpips-backbone", "--device", "cpu", "--score-config", str(score_config)]


def test_two_processes_give_the_scores_of_one(clip_cache, tiny_eval_checkpoint, tmp_path):
    root, ids = clip_cache
    score_config = small_score_config(tmp_path)  # 1 or 2 processes, the same scores
    assert main(_argv(root, tiny_eval_checkpoint, tmp_path / "one", score_config)) == 0
    cmd = [sys.executable, "-m", "accelerate.commands.launch", "--multi_gpu", "--num_processes", "2",
           "--num_machines", "1", "--mixed_precision", "no", "--dynamo_backend", "no",
           "--main_process_port", str(free_port()), "-m", "dtwm_ros.cli",
           *_argv(root, tiny_eval_checkpoint, tmp_path / "two", score_config)]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=420, env=env)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "2 process(es)" in proc.stderr and f"scored {len(ids)} clip(s)" in proc.stdout

    shards = sorted((tmp_path / "two" / "shards").glob("rank*.csv"))
    per_shard = [len(ScoreTable.read([s])) for s in shards]
    assert len(shards) == 2 and per_shard == [2, 1]  # each process scored its own clips
    one = {r["clip_id"]: r for r in ScoreTable.read([tmp_path / "one" / "scores.csv"]).rows}
    two = {r["clip_id"]: r for r in ScoreTable.read([tmp_path / "two" / "scores.csv"]).rows}
    assert sorted(one) == sorted(two) == sorted(ids)
    for cid, r in one.items():
        assert set(r) == set(two[cid])
        for col, v in r.items():
            if isinstance(v, float):
                np.testing.assert_allclose(two[cid][col], v, rtol=1e-6, atol=1e-9, err_msg=f"{cid} {col}")
            else:
                assert two[cid][col] == v, (cid, col)

"""The driver's Runner: what it records of each command, and how stage times add up."""

from __future__ import annotations

import json
import sys

import pytest

from experiments.synthetic_reproduction.stage_runner import Runner

DRIVER = "experiments.synthetic_reproduction.reproduce_synthetic"

QUICK = [sys.executable, "-c", "import time; time.sleep(0.2)"]


def _times(out) -> dict:
    return json.loads((out / "timings.json").read_text())


def test_a_resumed_stage_adds_its_time_and_a_redone_one_replaces_it(tmp_path):
    # what an earlier session recorded: a training stopped at its checkpoint, and a corpus
    (tmp_path / "timings.json").write_text(json.dumps({"train/x": 100.0, "synth": 100.0}))
    run = Runner(tmp_path, tmp_path / "w", threads=1, train_module=DRIVER)
    run._run(QUICK, ["quick"], "train/x", "resumed from its checkpoint")
    # a fresh machine regenerates the corpus whole (--overwrite): one generation, not two
    run._run(QUICK, ["quick"], "synth", "corpus", redo=True)
    times = _times(tmp_path)
    assert 100.2 <= times["train/x"] < 150
    assert 0.2 <= times["synth"] < 50


def test_each_command_is_recorded_as_typed_and_a_failure_says_where_to_resume(tmp_path):
    run = Runner(tmp_path, tmp_path / "w", threads=1, train_module=DRIVER)
    with pytest.raises(SystemExit, match="stage 'bad' failed"):
        run._run([sys.executable, "-c", "raise SystemExit(3)"], ["dtwm", "bad", "--x"], "bad", "n")
    log = (tmp_path / "commands.sh").read_text()
    assert "# n\nOMP_NUM_THREADS=1 dtwm bad --x\n" in log
    assert "failed (exit 3); a rerun resumes here" in log

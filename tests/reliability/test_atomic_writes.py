"""Issue #29 item 6: nothing lost, nothing half-written, when a run is killed or the disk fills.

``dtwm bag`` writes its bag under a staging folder and renames it when complete; checkpoints
(``dtwm_model.checkpoint.save_checkpoint``) are staged, fsynced and renamed in. The kills are
made deterministic by running the real command in a child whose writer blocks at a chosen
point (a marker file says it got there) before the SIGKILL; a full disk is a write that fails
with ENOSPC (the test cannot mount a tmpfs).
"""

from __future__ import annotations

import dataclasses
import errno
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _child(code: str, marker: Path) -> subprocess.Popen:
    """Run ``code`` in a child Python; returns once ``marker`` exists (the block is reached)."""
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-c", textwrap.dedent(code)], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 240
    while not marker.exists():
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            raise AssertionError(f"the child never reached its block:\n{proc.communicate()[0]}")
        time.sleep(0.05)
    return proc


def _kill(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGKILL)
    proc.wait(30)


def _enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


# ------------------------------------------------------------------------------- dtwm bag
@pytest.fixture(scope="module")
def episode(tmp_path_factory) -> Path:
    from dtwm_data.synth import SynthConfig, synthesize_corpus

    root = tmp_path_factory.mktemp("atomic_bag")  # the shortest the synthesizer writes
    (ep,) = synthesize_corpus(root / "egotouch", config=SynthConfig(episodes=1, seed=7,
                                                                     frames=(49, 49)))
    return Path(ep)


def test_a_killed_dtwm_bag_leaves_no_bag_and_the_next_run_completes(episode, tmp_path):
    from dtwm_bags.reader import BagReader

    out, marker = tmp_path / "bag", tmp_path / "blocked"
    proc = _child(f"""
        import time
        from pathlib import Path
        import dtwm_bags.convert as cv
        write = cv._write_frame
        def slow(w, ep, ts, build, i, frame):
            write(w, ep, ts, build, i, frame)
            if i == 20:  # mid-write: 21 frames of the episode are in the bag file
                Path({str(marker)!r}).touch()
                time.sleep(600)
        cv._write_frame = slow
        from dtwm_ros.cli import main
        main(["bag", "--episode", {str(episode)!r}, "--out", {str(out)!r}])
    """, marker)
    _kill(proc)
    assert not out.exists()  # nothing that looks like a bag
    assert [p.name for p in tmp_path.iterdir() if p.name != "blocked"] == [".bag.partial"]
    from dtwm_bags.convert import convert_episode

    summary = convert_episode(episode, out)  # the stale staging folder is no obstacle
    with BagReader(out) as bag:
        assert bag.duration_s == pytest.approx(summary.duration_s)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag", "blocked"]


def test_a_full_disk_during_dtwm_bag_is_a_clear_error_and_leaves_nothing(episode, tmp_path,
                                                                         monkeypatch, capsys):
    import dtwm_bags.convert as cv
    from dtwm_ros.cli import main

    write, calls = cv._Writer.write, []

    def filling(self, topic, time_ns, msg):
        calls.append(topic)
        if len(calls) > 30:
            _enospc()
        write(self, topic, time_ns, msg)

    monkeypatch.setattr(cv._Writer, "write", filling)
    out = tmp_path / "bag"
    assert main(["bag", "--episode", str(episode), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(out) in err and "No space left on device" in err, err
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------------ checkpoints
@pytest.fixture(scope="module")
def clips(tmp_path_factory) -> tuple[Path, Path]:
    """A synthetic clip cache and a one-block tiny config (seconds of CPU per step)."""
    from dtwm_data.clips import build_clip_cache
    from dtwm_data.synth import SynthConfig, synthesize_corpus
    from dtwm_model.network.pipeline_config import DTWMConfig

    root = tmp_path_factory.mktemp("atomic_train")
    synthesize_corpus(root / "corpus", config=SynthConfig(episodes=1, frames=(150, 150)))
    build_clip_cache(root / "corpus", root / "clips", progress=False)
    cfg = DTWMConfig.tiny()
    tr = dataclasses.replace(cfg.model.transformer, num_layers=1)
    cfg = dataclasses.replace(
        cfg, model=dataclasses.replace(cfg.model, transformer=tr, tactile=dataclasses.replace(
            cfg.model.tactile, injection_blocks=(0,))),
        codec=dataclasses.replace(cfg.codec, fit_max_clips=3),
        train=dataclasses.replace(cfg.train, batch_size=1, log_every=1, save_every=2))
    (root / "micro.json").write_text(cfg.to_json())
    return root / "clips", root / "micro.json"


def _train_args(clips, config, out, steps: int, *extra: str) -> list[str]:
    return ["train", "--clips", str(clips), "--config", str(config), "--split", "all",
            "--out", str(out), "--steps", str(steps), "--no-progress", *extra]


@pytest.mark.slow
def test_dtwm_train_killed_during_a_checkpoint_save_resumes_from_the_last_complete(clips,
                                                                                  tmp_path):
    from dtwm_model.checkpoint import is_checkpoint, read_trainer_state
    from dtwm_ros.cli import main

    out, marker = tmp_path / "run", tmp_path / "blocked"
    proc = _child(f"""
        import time
        from pathlib import Path
        import dtwm_model.checkpoint as ck
        save = ck.save_tensors
        def slow(tensors, path, metadata=None):
            save(tensors, path, metadata)
            if "step-000004" in str(path):  # the second checkpoint, its weights half written
                Path({str(marker)!r}).touch()
                time.sleep(600)
        ck.save_tensors = slow
        from dtwm_ros.cli import main
        main({_train_args(*clips, out, 6)!r})
    """, marker)
    _kill(proc)
    saved = out / "checkpoints"
    assert sorted(p.name for p in saved.iterdir() if not p.name.startswith(".")) == ["step-000002"]
    assert read_trainer_state(saved / "step-000002")["step"] == 2
    assert main(_train_args(*clips, out, 4, "--resume", str(saved / "step-000002"))) == 0
    assert is_checkpoint(out) and read_trainer_state(out)["step"] == 4
    log = [json.loads(x) for x in (out / "training_log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in log if "loss" in r] == [1, 2, 3, 4]  # continued at 3
    # what the kill left is a hidden staging folder (cleared by the next save of step 4)
    assert [p.name for p in saved.iterdir() if p.name != "step-000002"] == [".step-000004.partial"]


def test_a_full_disk_during_a_checkpoint_save_keeps_the_previous_one(tmp_path, monkeypatch):
    import torch

    import dtwm_model.checkpoint as ck
    from dtwm_model.network.pipeline_config import DTWMConfig

    cfg = DTWMConfig.tiny()
    model = torch.nn.Linear(2, 2)
    monkeypatch.setattr("dtwm_model.network.loading.trainable_state_dict",
                        lambda m: dict(m.state_dict()))
    path = ck.save_checkpoint(tmp_path / "ckpt", model, cfg, step=1)
    before = {f.name: f.read_bytes() for f in path.iterdir()}
    monkeypatch.setattr(ck, "save_tensors", _enospc)
    with pytest.raises(OSError, match="No space left") as failed:
        ck.save_checkpoint(path, model, cfg, step=2)
    assert str(path) in str(failed.value)
    assert {f.name: f.read_bytes() for f in path.iterdir()} == before  # step 1, whole
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ckpt"]  # no staging left

"""The experiment driver's commands: each one recorded as typed and timed, several at once.

``reproduce_synthetic`` runs every stage through a :class:`Runner`, which appends the command to
``<out>/commands.sh`` and its wall time to ``<out>/timings.json`` (committed with the results,
so the wall times survive a lost work folder), and
marks a finished stage with ``<work>/.done/<stage>`` so a rerun skips it.
"""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def rel(path: Path) -> str:
    """A path relative to the repository when inside it (so recorded commands are portable)."""
    try:
        return str(Path(path).resolve().relative_to(REPO))
    except ValueError:
        return str(path)


class Runner:
    """Runs commands in the repository root with ``threads`` CPU threads each, records each one
    (``commands.sh``) and its time. ``train_module``: the module whose ``seeded-train``
    subcommand :meth:`train` calls."""

    def __init__(self, out: Path, work: Path, threads: int, train_module: str):
        self.threads, self.train_module = threads, train_module
        self.log_path = Path(out) / "commands.sh"
        self.timings_path = Path(out) / "timings.json"
        self.timings: dict[str, float] = (json.loads(self.timings_path.read_text())
                                          if self.timings_path.is_file() else {})
        self._lock = threading.Lock()  # --jobs > 1: commands record and time from several threads
        self.env = {**os.environ, "OMP_NUM_THREADS": str(threads), "MKL_NUM_THREADS": str(threads),
                    "PYTHONHASHSEED": "0"}

    def record(self, shown: list[str], note: str = "") -> None:
        with self._lock, self.log_path.open("a") as f:
            if note:
                f.write(f"# {note}\n")
            if shown:
                f.write(f"OMP_NUM_THREADS={self.threads} {shlex.join(shown)}\n")

    def dtwm(self, args: list[str], key: str, note: str = "", redo: bool = False) -> None:
        """``dtwm <args>`` (run as ``python -m dtwm_ros.cli``), recorded as typed. ``redo``: the
        stage rebuilds its output from scratch (``--overwrite``), so its time replaces the
        recorded one; otherwise it resumes (training, evaluation) and its time adds to it."""
        self._run([sys.executable, "-m", "dtwm_ros.cli", *args], ["dtwm", *args], key, note, redo)

    def train(self, init_seed: int, args: list[str], key: str, note: str = "") -> None:
        """``dtwm train`` with the initial weights seeded (``seeded-train``)."""
        cmd = ["-m", self.train_module, "seeded-train", "--init-seed", str(init_seed), "--", *args]
        self._run([sys.executable, *cmd], ["python", *cmd], key, note)

    def _run(self, argv: list[str], shown: list[str], key: str, note: str,
             redo: bool = False) -> None:
        self.record(shown, note)
        print(f"\n$ {shlex.join(shown)}", flush=True)
        t0 = time.perf_counter()
        proc = subprocess.run(argv, cwd=REPO, env=self.env)
        with self._lock:
            before = 0.0 if redo else self.timings.get(key, 0.0)
            self.timings[key] = round(before + time.perf_counter() - t0, 1)
            self.timings_path.parent.mkdir(parents=True, exist_ok=True)
            self.timings_path.write_text(json.dumps(self.timings, indent=2) + "\n")
        if proc.returncode != 0:
            self.record([], f"failed (exit {proc.returncode}); a rerun resumes here")
            raise SystemExit(f"reproduce_synthetic: stage {key!r} failed (exit {proc.returncode}): "
                             f"{shlex.join(shown)}")


def run_jobs(tasks: list, jobs: int) -> None:
    """Call every task, ``jobs`` at a time in list order. After a failure no further task
    starts; the failure is raised once the running ones have finished (none is left half-run)."""
    failed = threading.Event()

    def guarded(task):
        if failed.is_set():
            return
        try:
            task()
        except BaseException:  # the driver's SystemExit included
            failed.set()
            raise

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        futures = [pool.submit(guarded, task) for task in tasks]
    for f in futures:
        f.result()


def done_path(work: Path, stage: str) -> Path:
    return Path(work) / ".done" / stage


def mark_done(work: Path, stage: str) -> None:
    done_path(work, stage).parent.mkdir(parents=True, exist_ok=True)
    done_path(work, stage).write_text(time.strftime("%Y-%m-%dT%H:%M:%S") + "\n")

"""dtwm_ros/process_exit.py: a torchrun worker of ``dtwm`` leaves without finalisation, with its
status and its printed output intact; any other process exits as usual."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# a witness of finalisation: an atexit handler runs on sys.exit, never on os._exit
CODE = ("import atexit, sys; from dtwm_ros import cli; "
        "atexit.register(lambda: print('finalised', flush=True)); "
        "cli.main = lambda argv=None: print('work done') or 3; cli.console()")


@pytest.mark.parametrize("worker", [False, True])
def test_console_leaves_a_launched_worker_without_finalisation(worker):
    env = {k: v for k, v in os.environ.items() if k != "TORCHELASTIC_RUN_ID"}
    if worker:
        env["TORCHELASTIC_RUN_ID"] = "test"
    res = subprocess.run([sys.executable, "-c", CODE], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 3, res.stderr
    assert res.stdout.splitlines()[0] == "work done"  # buffered output flushed either way
    assert ("finalised" in res.stdout) is not worker

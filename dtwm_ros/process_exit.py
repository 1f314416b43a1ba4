"""Leaving a process once its work is done, without interpreter finalisation.

Why: a thread still inside C++ when CPython finalises can abort the process ("terminate called
without an active exception", exit -6) after the work succeeded:

- the predictor's daemon threads (the model thread, the frame pacer, the self-evaluation
  publisher) still inside torch or rclpy C++ are ended by ``pthread_exit`` as they ask for the
  interpreter lock; the forced unwind through a noexcept C++ frame aborts (rclpy#1484; seen here
  after a lifecycle shutdown on a loaded machine);
- a ``torchrun`` / ``accelerate launch`` worker of ``dtwm eval`` whose scores were written and
  whose process group was destroyed still aborted in the static destructors at exit (seen once
  on a loaded machine, rank 1 of ``tests/evaluation/test_eval_sharded.py``).

Callers have closed what they wrote (files in ``with`` blocks, nodes and contexts destroyed), so
only Python's and C's stdio buffers and the logging handlers are left to flush.
"""

from __future__ import annotations

import os
import sys
from typing import NoReturn


def leave(code: int) -> NoReturn:
    """End the process with ``code`` at once: stdio and logging flushed, no finalisation."""
    import ctypes
    import logging

    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe: nothing to flush into
            pass
    try:
        ctypes.CDLL(None).fflush(None)  # rcutils writes through C stdio
    except (OSError, AttributeError):
        pass
    os._exit(code)


def launched_worker() -> bool:
    """True in a process that ``torchrun`` (``accelerate launch --multi_gpu``) started."""
    return bool(os.environ.get("TORCHELASTIC_RUN_ID"))

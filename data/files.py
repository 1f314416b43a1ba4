"""File-system helpers the atomic writers share (checkpoints in dtwm_model, bags in dtwm_bags)."""

from __future__ import annotations

import os
from pathlib import Path


def fsync_path(path: str | Path) -> None:
    """Flush ``path`` (a file, or a folder's entries) to the disk: a rename is durable only once
    the folder that holds it is synced."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)

"""Safe tensor files: safetensors written atomically and read with every error naming its file.

Below the network (the backbone loading reads the original Wan safetensors with it) and
re-exported by ``dtwm_model.checkpoint`` for checkpoint files. Importing it needs no torch.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import torch


def save_tensors(tensors: dict[str, torch.Tensor], path: Path, metadata: dict | None = None) -> None:
    """Write ``tensors`` to ``path`` atomically (a temporary file, then renamed)."""
    from safetensors.torch import save_file

    tmp = path.with_name(path.name + ".tmp")
    save_file({k: v.detach().cpu().contiguous() for k, v in tensors.items()}, str(tmp), metadata=metadata)
    os.replace(tmp, path)


def read_safetensors(path: str | Path, device: str = "cpu") -> dict[str, torch.Tensor]:
    """All tensors of one safetensors file.

    Raises:
        FileNotFoundError: ``path`` is missing (named).
        ValueError: ``path`` is not a readable safetensors file (truncated, corrupt), named.
    """
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint file missing: {path}")
    try:
        return load_file(str(path), device=device)
    except (SafetensorError, OSError) as exc:
        raise ValueError(f"{path}: not a readable safetensors file, truncated or corrupt "
                         f"({exc})") from exc

"""The package's own JSON documents (manifest, channel statistics, release predictor).

Each carries a ``format`` field; a missing file, unreadable JSON or a foreign format gives an
error that names the file (and the field), and the hint says which command writes it.
"""

from __future__ import annotations

import json
from pathlib import Path


def read_format_doc(path: str | Path, fmt: str, what: str, missing: str) -> dict:
    """The JSON object at ``path`` whose ``format`` is ``fmt``.

    Raises:
        FileNotFoundError: ``path`` is absent (message ``missing``).
        ValueError: not readable JSON (``what`` names the kind) or a wrong ``format`` field.
    """
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise FileNotFoundError(missing) from None
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not a readable {what} ({exc})") from exc
    if not isinstance(doc, dict) or doc.get("format") != fmt:
        raise ValueError(f"{path}: field 'format' must be {fmt!r}")
    return doc


def write_format_doc(path: str | Path, doc: dict) -> Path:
    """Write ``doc`` (with its ``format`` field) as indented JSON to ``path``, creating the
    folder; returns the path. :func:`read_format_doc` reads it back."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=1) + "\n")
    return path

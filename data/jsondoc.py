"""The package's own JSON documents (manifest, channel statistics, release predictor).

Each carries a ``format`` field; a missing file, unreadable JSON or a foreign format gives an
error that names the file (and the field), and the hint says which command writes it. A class
stored as one document (channel statistics, a release predictor) gets ``save`` / ``load`` from
:class:`FormatDocument`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import ClassVar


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


class FormatDocument:
    """``save`` / ``load`` for a class stored as one JSON document of this package.

    A subclass names its document (class attributes ``DOC_FORMAT``, the ``format`` value;
    ``DOC_NAME``, what the errors call it; ``DOC_HINT``, which command writes it) and defines
    ``to_dict()`` (the document, ``format`` included) and ``_from_doc(doc, path)`` (an instance
    from a document whose ``format`` is checked; its errors name ``path`` and the field).
    """

    DOC_FORMAT: ClassVar[str]
    DOC_NAME: ClassVar[str]
    DOC_HINT: ClassVar[str]

    def save(self, path: str | Path) -> Path:
        """Write ``to_dict()`` to ``path`` (creating the folder) and return the path."""
        return write_format_doc(path, self.to_dict())

    @classmethod
    def load(cls, path: str | Path):
        """Read a document written by :meth:`save`; errors name the file and the field."""
        path = Path(path)
        doc = read_format_doc(path, cls.DOC_FORMAT, f"{cls.DOC_NAME} JSON",
                              f"{cls.DOC_NAME} {path} not found; {cls.DOC_HINT}")
        return cls._from_doc(doc, path)

"""Per-clip score files: the single source of every table and figure.

One row per (clip, split, model, run) with the metadata columns :data:`META_COLUMNS` and one
column per metric (NaN where a metric is undefined for the clip, e.g. LPIPS_hand without a
usable skeleton). The format is CSV (``.csv``), appended row by row so an interrupted run
loses at most the clip in flight; ``.parquet`` is read and written too when pyarrow is
installed (it is not a dependency).
"""

from __future__ import annotations

import csv
import math
import warnings
from collections import defaultdict
from pathlib import Path
from typing import Collection, Iterable, Sequence

import numpy as np

META_COLUMNS = ("clip_id", "split", "model", "run", "frame_start", "frame_stop", "lpips_backbone")
KEY_COLUMNS = ("clip_id", "split", "model", "run")
RANDOM_SUFFIX = "_random_backbone"
"""Suffix of an LPIPS column scored with a random AlexNet trunk (``LPIPSMetric(random_backbone=True)``)."""
_TEXT = {"clip_id", "split", "model", "run", "lpips_backbone"}


def _parse(column: str, value: str):
    if column in _TEXT:
        return value
    if value == "" or value.lower() == "nan":
        return float("nan")
    return float(value)


def _format(value) -> str:
    if isinstance(value, str):
        return value
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "nan"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    return repr(float(value))


def _pyarrow():
    try:
        import pyarrow  # noqa: F401
        import pyarrow.parquet as pq
    except ImportError as e:
        raise RuntimeError("Parquet score files need pyarrow (pip install pyarrow); use .csv") from e
    return pq


class ScoreWriter:
    """Appends rows to a CSV score file, creating it with ``columns`` (meta columns first).

    Reopening an existing file (resuming) requires the same columns; a mismatch raises an
    error naming the file rather than writing rows that would not line up.
    """

    def __init__(self, path: str | Path, metrics: Sequence[str]):
        self.path = Path(path)
        self.columns = list(META_COLUMNS) + [m for m in metrics if m not in META_COLUMNS]
        if self.path.suffix == ".parquet":
            raise ValueError(f"{self.path}: appendable score files are CSV; convert with write_scores")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        exists = self.path.is_file() and self.path.stat().st_size > 0
        if exists:
            with open(self.path, newline="") as f:
                header = next(csv.reader(f), [])
            if header != self.columns:
                raise ValueError(
                    f"{self.path}: existing score file has columns {header[len(META_COLUMNS):]}, "
                    f"this run writes {self.columns[len(META_COLUMNS):]}; use another --out"
                )
        self._file = open(self.path, "a", newline="")
        self._writer = csv.writer(self._file)
        if not exists:
            self._writer.writerow(self.columns)
            self._file.flush()

    def write(self, row: dict) -> None:
        missing = [c for c in META_COLUMNS if c not in row]
        if missing:
            raise ValueError(f"score row lacks {missing}")
        unknown = set(row) - set(self.columns)
        if unknown:
            raise ValueError(f"{self.path}: row has columns {sorted(unknown)} not in the file")
        self._writer.writerow([_format(row.get(c, float("nan"))) for c in self.columns])
        self._file.flush()

    def close(self) -> None:
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _read_csv(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in KEY_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(f"{path}: not a score file (no column {missing})")
        rows = []
        for line, raw in enumerate(reader, start=2):
            try:
                rows.append({k: _parse(k, v) for k, v in raw.items() if k is not None})
            except (TypeError, ValueError) as e:
                raise ValueError(f"{path}, line {line}: {e}") from None
    return rows


def _read_parquet(path: Path) -> list[dict]:
    table = _pyarrow().read_table(path)
    rows = table.to_pylist()
    for r in rows:
        for k, v in r.items():
            if k not in _TEXT and v is None:
                r[k] = float("nan")
            elif k in _TEXT:
                r[k] = "" if v is None else str(v)
    return rows


def write_scores(path: str | Path, rows: Sequence[dict]) -> None:
    """Write rows at once as CSV or (with pyarrow) Parquet, by the file suffix."""
    path = Path(path)
    metrics = sorted({k for r in rows for k in r} - set(META_COLUMNS))
    if path.suffix == ".parquet":
        import pyarrow as pa

        columns = list(META_COLUMNS) + metrics
        _pyarrow().write_table(pa.Table.from_pylist([{c: r.get(c) for c in columns} for r in rows]), path)
        return
    if path.exists():
        path.unlink()
    with ScoreWriter(path, metrics) as w:
        for r in rows:
            w.write(r)


class ScoreTable:
    """Rows of one or more score files, with the selections the tables need."""

    def __init__(self, rows: Iterable[dict]):
        self.rows = list(rows)
        self.columns = sorted({k for r in self.rows for k in r})

    @classmethod
    def read(cls, paths: Sequence[str | Path]) -> "ScoreTable":
        """Read score files; a (clip, split, model, run) present twice keeps its last row."""
        merged: dict[tuple, dict] = {}
        duplicates = 0
        for p in paths:
            p = Path(p)
            if not p.is_file():
                raise FileNotFoundError(f"score file {p} does not exist")
            for r in _read_parquet(p) if p.suffix == ".parquet" else _read_csv(p):
                key = tuple(r[c] for c in KEY_COLUMNS)
                duplicates += key in merged
                merged[key] = r
        if duplicates:
            warnings.warn(f"{duplicates} duplicate score rows; the last read was kept", stacklevel=2)
        return cls(merged.values())

    def __len__(self) -> int:
        return len(self.rows)

    def has(self, metric: str) -> bool:
        return any(metric in r and np.isfinite(r[metric]) for r in self.rows)

    def models(self) -> list[str]:
        return list(dict.fromkeys(r["model"] for r in self.rows))

    def splits(self) -> list[str]:
        return list(dict.fromkeys(r["split"] for r in self.rows))

    def runs(self, model: str, split=None) -> list[str]:
        return sorted({r["run"] for r in self.select(model=model, split=split).rows})

    def select(
        self, model: str | None = None, split: str | Collection[str] | None = None, run: str | None = None
    ) -> "ScoreTable":
        """Rows of one model / split (or any of several splits) / run; None keeps all."""
        splits = {split} if isinstance(split, str) else (None if split is None else set(split))

        def keep(r):
            return (model is None or r["model"] == model) and (splits is None or r["split"] in splits) and (
                run is None or r["run"] == run
            )

        return ScoreTable(r for r in self.rows if keep(r))

    def values(self, metric: str, model: str, split=None) -> dict[tuple[str, str], float]:
        """``{(clip_id, run): value}`` of one model (NaN where undefined or absent). A clip
        listed under several of the selected splits keeps one value per run."""
        return {
            (r["clip_id"], r["run"]): float(r.get(metric, float("nan")))
            for r in self.select(model=model, split=split).rows
        }

    def per_clip(self, metric: str, model: str, split=None) -> dict[str, float]:
        """``{clip_id: value averaged over the model's runs}`` (finite values only)."""
        from .stats import average_over_runs

        return average_over_runs(self.values(metric, model, split))

    def run_means(self, metric: str, model: str, split=None) -> dict[str, float]:
        """``{run: mean over the run's clips}`` of the finite values."""
        acc: dict[str, list[float]] = defaultdict(list)
        for (_, run), v in self.values(metric, model, split).items():
            if np.isfinite(v):
                acc[run].append(v)
        return {run: float(np.mean(v)) for run, v in sorted(acc.items())}

    def with_splits(self, lists: dict[str, Sequence[str]]) -> "ScoreTable":
        """Add, for each split list not already among the rows' splits, copies of the rows of
        its clips labelled with that split (e.g. the ID / OOD tiers of a scored
        ``session_heldout``). A clip scored under several splits is copied once per model/run."""
        present = set(self.splits())
        extra = []
        for name, ids in lists.items():
            if name in present:
                continue
            wanted, seen = set(ids), set()
            for r in self.rows:
                key = (r["clip_id"], r["model"], r["run"])
                if r["clip_id"] in wanted and key not in seen:
                    seen.add(key)
                    extra.append({**r, "split": name})
        return ScoreTable(self.rows + extra)

    def scored(self) -> set[tuple[str, str, str, str]]:
        """The (clip_id, split, model, run) keys present (resuming skips them)."""
        return {tuple(r[c] for c in KEY_COLUMNS) for r in self.rows}

"""The one base of every typed config: validation helper and the JSON round trip.

Configs are dataclasses with a docstring per field and a ``__post_init__`` that validates with
:func:`check` or, for a table of rules, :func:`check_fields` (lerobot's pattern), so a bad value fails where it is read, naming the field.
:class:`ConfigBase` gives them ``to_dict`` / ``from_dict`` / ``to_json`` / ``from_json``:

* ``to_dict``: nested dataclasses become dicts, tuples lists (plain JSON types);
* ``from_dict``: an unknown field is an error naming it and where it sits
  (``ModelConfig.tactile: unknown field(s) ['x']``); nested dataclass fields recurse, and lists
  become tuples for tuple-typed fields, so a round trip compares equal;
* ``from_json``: a file path or a JSON string; every error names the file.

Pure Python (no numpy, no torch), so every layer can use it.
"""

from __future__ import annotations

import dataclasses
import json
import types
import typing
from pathlib import Path
from typing import Any


def check(cond: bool, where: str, msg: str) -> None:
    """Raise ``ValueError("<where>: <msg>")`` unless ``cond`` (``where``: Class.field)."""
    if not cond:
        raise ValueError(f"{where}: {msg}")



def check_fields(cfg: Any, rules: dict[str, tuple[bool, str]]) -> None:
    """:func:`check` every ``{field: (ok, rule)}`` of the config ``cfg`` in order: the first
    broken rule raises ``ValueError("<Class>.<field>: <rule>, got <value>")``."""
    for name, (ok, rule) in rules.items():
        check(ok, f"{type(cfg).__name__}.{name}", f"{rule}, got {getattr(cfg, name)!r}")


def config_to_dict(cfg: Any) -> Any:
    """Dataclass (nested) -> plain JSON types; tuples become lists."""
    if dataclasses.is_dataclass(cfg) and not isinstance(cfg, type):
        return {f.name: config_to_dict(getattr(cfg, f.name)) for f in dataclasses.fields(cfg)}
    if isinstance(cfg, (list, tuple)):
        return [config_to_dict(v) for v in cfg]
    if isinstance(cfg, dict):
        return {k: config_to_dict(v) for k, v in cfg.items()}
    return cfg


def config_from_dict(cls: type, data: dict, where: str | None = None) -> Any:
    """Plain dict -> dataclass ``cls``; unknown fields are an error naming them and ``where``."""
    where = where or cls.__name__
    if not isinstance(data, dict):
        raise ValueError(f"{where}: expected a JSON object, got {type(data).__name__}")
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ValueError(f"{where}: unknown field(s) {unknown}; known: {sorted(names)}")
    hints = typing.get_type_hints(cls)
    return cls(**{name: _coerce(hints[name], value, f"{where}.{name}")
                  for name, value in data.items()})


def _coerce(tp: Any, value: Any, where: str) -> Any:
    if dataclasses.is_dataclass(tp):
        return config_from_dict(tp, value, where)
    origin = typing.get_origin(tp)
    if origin is tuple and isinstance(value, list):
        return tuple(value)
    if origin in (typing.Union, types.UnionType) and isinstance(value, list) \
            and any(typing.get_origin(a) is tuple for a in typing.get_args(tp)):
        return tuple(value)
    return value


class ConfigBase:
    """``to_dict`` / ``from_dict`` / ``to_json`` / ``from_json`` for a dataclass config."""

    def to_dict(self) -> dict:
        return config_to_dict(self)

    @classmethod
    def from_dict(cls, data: dict):
        return config_from_dict(cls, data)

    def to_json(self, path: str | Path | None = None) -> str:
        """The config as indented JSON; also written to ``path`` when given."""
        text = json.dumps(self.to_dict(), indent=2)
        if path is not None:
            Path(path).write_text(text + "\n")
        return text

    @classmethod
    def from_json(cls, source: str | Path):
        """Load from a JSON file path or a JSON string; errors name the file."""
        text = str(source)
        path = Path(text) if not text.lstrip().startswith("{") else None
        if path is not None:
            if not path.is_file():
                raise FileNotFoundError(f"config file not found: {path}")
            text = path.read_text()
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path or 'config JSON'}: not valid JSON ({exc})") from exc
        try:
            return cls.from_dict(data)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{path or 'config JSON'}: {exc}") from exc

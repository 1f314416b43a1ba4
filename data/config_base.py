"""The one base of every typed config: validation helper and the JSON round trip.

Configs are dataclasses with a docstring per field and a ``__post_init__`` that validates with
:func:`check` or, for a table of rules, :func:`check_fields` (lerobot's pattern), so a bad value
fails where it is read, naming the field. The rules many configs share ("these fields must be
>= 1", "must lie in (0, 1]") are built by :func:`at_least`, :func:`above` and :func:`within`.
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
import numbers
import types
import typing
from pathlib import Path
from typing import Any


def check(cond: bool, where: str, msg: str) -> None:
    """Raise ``ValueError("<where>: <msg>")`` unless ``cond`` (``where``: Class.field)."""
    if not cond:
        raise ValueError(f"{where}: {msg}")


Rules = dict[str, tuple[bool, str]]
"""``{field: (ok, rule)}``, what :func:`check_fields` reads; ``rule`` says what a good value is."""


def check_fields(cfg: Any, rules: Rules) -> None:
    """:func:`check` every ``{field: (ok, rule)}`` of the config ``cfg`` in order: the first
    broken rule raises ``ValueError("<Class>.<field>: <rule>, got <value>")``."""
    for name, (ok, rule) in rules.items():
        check(ok, f"{type(cfg).__name__}.{name}", f"{rule}, got {getattr(cfg, name)!r}")


# The rules many configs repeat, each for several fields at once; merge them into the table
# given to check_fields: ``check_fields(self, {**at_least(self, 1, "a", "b"), "c": (...)})``.
def at_least(cfg: Any, bound: float, *names: str) -> Rules:
    """Each named field of ``cfg`` must be ``>= bound``."""
    return _each(cfg, names, lambda v: v >= bound, f"must be >= {bound}")


def above(cfg: Any, bound: float, *names: str) -> Rules:
    """Each named field of ``cfg`` must be ``> bound``."""
    return _each(cfg, names, lambda v: v > bound, f"must be > {bound}")


_ENDS = {"both": (True, True), "left": (True, False), "right": (False, True), "neither": (False, False)}


def within(cfg: Any, low: float, high: float, *names: str, closed: str = "both") -> Rules:
    """Each named field of ``cfg`` must lie between ``low`` and ``high``; ``closed`` says which
    ends belong to the interval, as in ``pandas.Interval``: 'both', 'left', 'right', 'neither'."""
    if closed not in _ENDS:
        raise ValueError(f"closed must be one of {tuple(_ENDS)}, got {closed!r}")
    left, right = _ENDS[closed]
    return _each(cfg, names,
                 lambda v: (low <= v if left else low < v) and (v <= high if right else v < high),
                 f"must lie in {'[' if left else '('}{low}, {high}{']' if right else ')'}")


def _each(cfg: Any, names: tuple[str, ...], test, rule: str) -> Rules:
    # A value that is not a real number breaks the rule, so it is reported naming the field
    # instead of raising an unnamed TypeError from the comparison.
    return {name: (isinstance(v := getattr(cfg, name), numbers.Real) and bool(test(v)), rule)
            for name in names}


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

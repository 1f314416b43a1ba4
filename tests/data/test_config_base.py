"""The config base: every data-layer config round-trips through JSON, refuses unknown fields
by name, validates naming ``Class.field``, and documents each field."""

from __future__ import annotations

import ast
import dataclasses
import inspect
import sys

import pytest

from dtwm_data.clips import ClipConfig
from dtwm_data.config_base import ConfigBase, above, at_least, check, check_fields, within
from dtwm_data.contact_stats import EpisodeResampling, StatsConfig
from dtwm_data.skeleton import Pinhole
from dtwm_data.splits import SplitConfig
from dtwm_data.synth import SynthConfig
from dtwm_data.synth_events import ContactDynamics
from dtwm_data.window import WindowConfig

CONFIGS = (WindowConfig, SplitConfig, SynthConfig, StatsConfig, ClipConfig, ContactDynamics)


@pytest.mark.parametrize("cls", CONFIGS, ids=lambda c: c.__name__)
def test_defaults_round_trip_through_json(cls):
    cfg = cls()
    assert issubclass(cls, ConfigBase)
    assert cls.from_json(cfg.to_json()) == cfg
    with pytest.raises(ValueError, match=rf"{cls.__name__}: unknown field\(s\) \['nope'\]"):
        cls.from_dict({**cfg.to_dict(), "nope": 1})


def test_tuples_and_nested_values_come_back_equal(tmp_path):
    split = SplitConfig(heldout_scenes=("Home", "Office"), heldout_episodes=("Home/a/b",))
    assert SplitConfig.from_json(split.to_json(tmp_path / "s.json")) == split
    synth = SynthConfig(frames=(60, 90), dynamics=ContactDynamics())
    assert SynthConfig.from_dict(synth.to_dict()) == synth
    # the clip cache's fingerprint is the config as the manifest stores it (JSON types)
    clip = ClipConfig(camera=Pinhole.wilor_default(), max_gap=5)
    assert clip.fingerprint() == clip.to_dict() and clip.fingerprint()["camera"]["fx"] == clip.camera.fx


@pytest.mark.parametrize("cls, bad, where", [
    (WindowConfig, {"max_lag": -1.0}, "WindowConfig.max_lag"),
    (SplitConfig, {"heldout_fraction": 1.0}, "SplitConfig.heldout_fraction"),
    (SplitConfig, {"long_episode_min_clips": 1}, "SplitConfig.long_episode_min_clips"),
    (SynthConfig, {"wrist_hw": (9, 16)}, "SynthConfig.wrist_hw"),
    (StatsConfig, {"ci": 1.0}, "StatsConfig.ci"),
    (ClipConfig, {"interpolation": "cubic"}, "ClipConfig.interpolation"),
])
def test_a_bad_value_is_refused_naming_the_field_and_the_value(cls, bad, where):
    (value,) = bad.values()
    with pytest.raises(ValueError, match=rf"^{where}: .*got {value!r}".replace("(", r"\(").replace(")", r"\)")):
        cls(**bad)


def test_check_names_where():
    check(True, "X.y", "unused")
    with pytest.raises(ValueError, match=r"^X\.y: must be odd$"):
        check(False, "X.y", "must be odd")


def test_check_fields_reports_the_first_broken_rule_with_class_field_and_value():
    cfg = StatsConfig()
    check_fields(cfg, {"n_splits": (True, "fine")})
    cfg.n_boot, cfg.ci = 0, 2.0
    with pytest.raises(ValueError, match=r"^StatsConfig\.n_boot: must be >= 1, got 0$"):
        check_fields(cfg, {"n_splits": (True, ""), "n_boot": (cfg.n_boot >= 1, "must be >= 1"),
                           "ci": (False, "must be in (0, 1)")})


@pytest.mark.parametrize("cls", CONFIGS, ids=lambda c: c.__name__)
def test_every_field_has_a_docstring(cls):
    documented = set()
    for owner in (c for c in cls.__mro__ if dataclasses.is_dataclass(c)):  # inherited fields too
        tree = ast.parse(inspect.getsource(sys.modules[owner.__module__]))
        node = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == owner.__name__)
        documented |= {item.target.id for item, nxt in zip(node.body, node.body[1:])
                       if isinstance(item, ast.AnnAssign) and isinstance(nxt, ast.Expr)
                       and isinstance(nxt.value, ast.Constant)}
    assert {f.name for f in dataclasses.fields(cls)} <= documented


@dataclasses.dataclass
class _Knobs:
    count: int = 3
    rate: float = 0.5
    name: str = "x"


@pytest.mark.parametrize("rules, broken, text", [
    (lambda c: at_least(c, 1, "count"), {"count": 0}, "must be >= 1"),
    (lambda c: at_least(c, 1, "count"), {"count": float("nan")}, "must be >= 1"),
    (lambda c: above(c, 0, "count", "rate"), {"rate": 0.0}, "must be > 0"),
    (lambda c: within(c, 0, 1, "rate", closed="right"), {"rate": 0.0}, "must lie in (0, 1]"),
    (lambda c: within(c, 0, 1, "rate", closed="left"), {"rate": 1.0}, "must lie in [0, 1)"),
    (lambda c: within(c, 0, 1, "rate", closed="neither"), {"rate": 1.0}, "must lie in (0, 1)"),
    (lambda c: within(c, 0, 255, "rate"), {"rate": 256}, "must lie in [0, 255]"),
    # a value of the wrong type breaks the rule by name instead of raising TypeError
    (lambda c: at_least(c, 1, "count"), {"count": "3"}, "must be >= 1"),
])
def test_shared_rules_hold_for_good_values_and_name_the_broken_field(rules, broken, text):
    good = _Knobs()
    table = rules(good)
    assert all(ok for ok, _ in table.values()) and {rule for _, rule in table.values()} == {text}
    bad = dataclasses.replace(good, **broken)
    (name,) = broken
    with pytest.raises(ValueError, match=rf"^_Knobs\.{name}: {text}, got ".replace("(", r"\(")
                       .replace(")", r"\)").replace("[", r"\[").replace("]", r"\]")):
        check_fields(bad, rules(bad))


def test_within_end_points_follow_closed_and_a_bad_closed_is_refused():
    c = _Knobs(rate=1.0)
    assert within(c, 0, 1, "rate")["rate"][0] and within(c, 0, 1, "rate", closed="right")["rate"][0]
    assert not within(c, 0, 1, "rate", closed="left")["rate"][0]
    with pytest.raises(ValueError, match="closed must be one of"):
        within(c, 0, 1, "rate", closed="open")


def test_episode_resampling_rules_are_shared_by_the_configs_built_on_it():
    assert issubclass(StatsConfig, EpisodeResampling)
    with pytest.raises(ValueError, match=r"^StatsConfig\.n_splits: must be >= 2, got 1$"):
        StatsConfig(n_splits=1)
    assert EpisodeResampling(n_boot=50).resampling_rules(min_boot=100)["n_boot"] == (False, "must be >= 100")

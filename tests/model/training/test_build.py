"""TrainOptions: the typed options of a training run, and dtwm train's command line into them."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from dtwm_model.commands.train import configure_parser
from dtwm_model.training.build import TrainOptions, build_trainer


def _parsed(*extra: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    configure_parser(parser)
    return parser.parse_args(["--clips", "c", "--out", "o", *extra])


def test_the_command_line_becomes_typed_options():
    options = TrainOptions.from_namespace(_parsed("--steps", "5", "--resume", "ck", "--no-progress"))
    assert options.clips == Path("c") and options.out == Path("o") and options.resume == Path("ck")
    assert options.steps == 5 and options.no_progress and options.heldout_clips == 8
    # every option of the command is a field: none is dropped on the way
    assert set(vars(_parsed())) == {f for f in TrainOptions.__dataclass_fields__}


@pytest.mark.parametrize("field, value, why", [("steps", 0, "TrainOptions.steps"),
                                               ("lr", -1.0, "TrainOptions.lr"),
                                               ("heldout_clips", 0, "TrainOptions.heldout_clips")])
def test_bad_options_are_refused_with_the_field_named(field, value, why):
    with pytest.raises(ValueError, match=why):
        TrainOptions(clips="c", out="o", **{field: value})


def test_build_trainer_takes_only_the_typed_options():
    with pytest.raises(TypeError, match="TrainOptions.from_namespace"):
        build_trainer(_parsed())

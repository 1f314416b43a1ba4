"""``standalone_main``: a command module run by itself parses with its own options and runs."""

from __future__ import annotations

import pytest

from dtwm_data.commands import standalone_main

DOC = "``dtwm x``: the first paragraph.\n\nThe rest, which --help leaves out."


def _configure(parser):
    parser.add_argument("--n", type=int, required=True)


def test_standalone_main_parses_runs_and_returns_the_status():
    seen = []
    assert standalone_main("dtwm x", DOC, _configure, lambda args: seen.append(args.n) or 3, ["--n", "4"]) == 3
    assert seen == [4]
    assert standalone_main("dtwm x", DOC, _configure, lambda args: None, ["--n", "1"]) == 0


def test_standalone_main_help_names_the_program_and_the_first_paragraph(capsys):
    with pytest.raises(SystemExit) as stop:
        standalone_main("dtwm x", DOC, _configure, lambda args: 0, ["--help"])
    out = capsys.readouterr().out
    assert stop.value.code == 0 and out.startswith("usage: dtwm x")
    assert "the first paragraph" in out and "The rest" not in out
    with pytest.raises(SystemExit) as stop:
        standalone_main("dtwm x", DOC, _configure, lambda args: 0, [])
    assert stop.value.code == 2 and "--n" in capsys.readouterr().err

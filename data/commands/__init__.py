"""The data layer's ``dtwm`` commands, and :func:`standalone_main`, which every package's command
modules share (it lives in the lowest layer so that each may import it)."""

from __future__ import annotations

import argparse
from collections.abc import Callable


def standalone_main(prog: str, doc: str, configure_parser: Callable[[argparse.ArgumentParser], None],
                    run: Callable[[argparse.Namespace], int], argv: list[str] | None = None) -> int:
    """``main()`` of a command module run by itself (``python -m``, ``accelerate launch -m``):
    the module's ``configure_parser`` on a parser named ``prog`` and described by the first
    paragraph of ``doc`` (the module docstring), then its ``run``; returns the exit status."""
    parser = argparse.ArgumentParser(prog=prog, description=doc.split("\n\n")[0])
    configure_parser(parser)
    return int(run(parser.parse_args(argv)) or 0)

"""``dtwm``: the command line of dtwm_ros. Each subcommand lives in its library's
``commands`` package and is imported only when it runs, so ``dtwm --help`` stays fast."""

from __future__ import annotations

import argparse
import importlib
import sys

from .process_exit import launched_worker, leave

# name -> (module, one-line help)
COMMANDS = {
    "synth": ("dtwm_data.commands.synth", "write a synthetic corpus in the EgoTouch layout"),
    "clips": ("dtwm_data.commands.clips", "plan 49-frame clips and write the clip cache"),
    "splits": ("dtwm_data.commands.splits", "write the split lists of a clip cache"),
    "stats": ("dtwm_data.commands.stats", "channel statistics and the contact/force analysis"),
    "bag": ("dtwm_bags.commands.bag", "convert an EgoTouch episode to a rosbag2 bag"),
    "train": ("dtwm_model.commands.train", "train DTWM (accelerate)"),
    "train-motion": ("dtwm_model.commands.train_motion", "fit a checkpoint's motion layer (hands, camera)"),
    "distill": ("dtwm_model.commands.distill", "distil the multi-step sampler into a few-step student"),
    "predict": ("dtwm_model.commands.predict", "predict clips and write video + contact sheet"),
    "model-info": ("dtwm_model.commands.model_info", "parameter counts per group, as JSON"),
    "score": ("dtwm_eval.commands.score", "score predicted clips against ground truth"),
    "eval": ("dtwm_eval.commands.eval", "predict and score a split"),
    "tables": ("dtwm_eval.commands.tables", "the paper's tables and figures from score files"),
    "power": ("dtwm_eval.commands.power", "clips and seeds a DTWM - control comparison needs"),
}


def _load(name: str):
    module_name, _ = COMMANDS[name]
    return importlib.import_module(module_name)


def build_parser(argv: list[str]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="dtwm", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    # Import only the command being run (plus nothing for --help) to keep start-up cheap.
    wanted = next((a for a in argv if not a.startswith("-")), None)
    for name, (_, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if name == wanted:
            _load(name).configure_parser(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(argv).parse_args(argv)
    return int(_load(args.command).run(args) or 0)


def console() -> None:
    """The ``dtwm`` executable and ``python -m dtwm_ros.cli``: ``main``'s status as the exit
    code. A worker that ``accelerate launch`` started leaves without finalisation, where gloo's
    and torch's C++ threads could abort it after its work is done (``process_exit``)."""
    code = main()
    if launched_worker():
        leave(code)
    sys.exit(code)


if __name__ == "__main__":
    console()

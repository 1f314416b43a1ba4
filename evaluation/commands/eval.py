"""``dtwm eval --checkpoint C --clips DIR --split S --out DIR``: predict and score a split.

``--baseline held_frame`` scores a forecast without a model (``dtwm_eval.baselines``) instead.

Sharded across processes with accelerate (``accelerate launch --multi_gpu --num_processes N
-m dtwm_ros.cli eval ...``; on a machine without CUDA the processes join over gloo on the CPU):
each process takes every N-th clip and writes ``<out>/shards/rank<i>.csv``; rerunning resumes
(clips already in a shard are skipped); the main process merges everything into
``<out>/scores.csv`` at the end and prints the summary of every process's rows. A clip's
prediction and scores do not depend on the number of processes (its noise seed derives from
its id; ``tests/evaluation/test_eval_sharded.py``). ``--save-predictions``
also keeps the frames as ``<out>/predictions/<clip_id>.npz`` (the format ``dtwm score`` reads).
``--frames-size`` picks the size predicted at (default: the checkpoint's, as the node publishes;
``model`` for the model resolution, as evaluations before 2026-12-22 did).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from dtwm_model.commands.backbone_args import add_backbone_args, backbone_paths

from ..baselines import BASELINES
from ..evaluate import EvalJob, evaluate_clips, merge_shards, scored_keys, shard, shard_path
from ..io import ClipCacheGroundTruth
from ..scores import ScoreWriter
from ._common import add_scoring_args, build_scorer, print_summary, write_config


def _setting(text: str) -> tuple[str, object]:
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"--set wants KEY=VALUE, got {text!r}")
    key, value = text.split("=", 1)
    try:
        return key.strip(), json.loads(value)
    except json.JSONDecodeError:
        return key.strip(), value


def configure_parser(p: argparse.ArgumentParser) -> None:
    who = p.add_mutually_exclusive_group(required=True)
    who.add_argument("--checkpoint", help="checkpoint folder ('default' = the bundled tiny checkpoint)")
    who.add_argument("--baseline", choices=sorted(BASELINES),
                     help="a forecast without a model instead (held_frame: frame K held at the clip's "
                          "resolution)")
    p.add_argument("--clips", type=Path, required=True, help="clip cache (with splits/)")
    p.add_argument("--split", required=True, help="split list of the clip cache (e.g. heldout_episodes)")
    p.add_argument("--out", type=Path, required=True, help="output folder (shards/, scores.csv)")
    p.add_argument("--model", default=None, help="model name of the rows (default: checkpoint folder name)")
    p.add_argument("--run", default="1", help="run label of the rows (default 1)")
    p.add_argument("--seed", type=int, default=0, help="base noise seed; per-clip seeds derive from it")
    p.add_argument("--set", dest="settings", type=_setting, action="append", default=[], metavar="KEY=VALUE",
                   help="sampler setting for the predictor (num_inference_steps, guidance_scale, "
                        "footprint_sigma, tactile_scale (0 = no touch anywhere), ...); repeatable")
    p.add_argument("--world-model", choices=("full", "motion", "held"), default="full",
                   help="which parts of the checkpoint predict: full (default), motion (the motion layer's "
                        "forecast alone, no transformer) or held (frame K); the node's world_model "
                        "parameter. Rows of another than full are named <model>_<world model> by default")
    add_backbone_args(p)
    p.add_argument("--prompt-cache", type=Path, default=None, help="prompt-embedding cache folder of the text encoder")
    p.add_argument("--device", default=None, help="torch device (default: accelerate's device for this process)")
    p.add_argument("--save-predictions", action="store_true", help="keep <out>/predictions/<clip_id>.npz")
    p.add_argument("--limit", type=int, default=None, help="evaluate at most this many clips of the split")
    p.add_argument("--frames-size", default="checkpoint",
                   help="size the frames are predicted at: checkpoint (default: the size the checkpoint "
                        "names, as the node publishes), model (the model resolution, upsampled by the "
                        "scorer), camera (the clip's own size) or HxW; the scorer then resizes to its size")
    add_scoring_args(p)


def _load_predictor(args, device):
    if args.baseline:
        return BASELINES[args.baseline]()
    try:
        from dtwm_model.inference.predictor import Predictor
    except ImportError as e:
        raise SystemExit(f"error: dtwm eval needs dtwm_model.inference.predictor ({e})")
    path = None if args.checkpoint == "default" else Path(args.checkpoint)
    return Predictor.from_checkpoint(path, device, **backbone_paths(args), cache_dir=args.prompt_cache,
                                     **{"world_model": args.world_model, **dict(args.settings)})


def run(args) -> int:
    import torch
    from accelerate import PartialState
    from accelerate.utils import gather_object

    # without cpu=True a process group on a machine without CUDA is not formed at all: each
    # process would think it is alone and score every clip
    on_cpu = (args.device or "").startswith("cpu") or not torch.cuda.is_available()
    state = PartialState(cpu=on_cpu)
    device = args.device or str(state.device)
    source = ClipCacheGroundTruth(args.clips)
    ids = source.clip_ids(args.split)[: args.limit]
    model = args.model or args.baseline or (
        Path(args.checkpoint).resolve().name if args.checkpoint != "default" else "default")
    if not (args.model or args.baseline) and args.world_model != "full":
        model = f"{model}_{args.world_model}"  # rows of each world model apart in one scores.csv
    try:
        job = EvalJob(model=model, run=args.run, split=args.split, seed=args.seed,
                      save_dir=args.out / "predictions" if args.save_predictions else None,
                      frames_size=args.frames_size)
    except ValueError as e:
        raise SystemExit(f"error: --frames-size: {e}")
    args.out.mkdir(parents=True, exist_ok=True)
    done = scored_keys(args.out)
    mine = [c for c in shard(ids, state.process_index, state.num_processes)
            if (c, job.split, job.model, job.run) not in done]
    if state.is_main_process:
        print(f"{len(ids)} clips in {args.split}; {len(done)} rows already scored; "
              f"{state.num_processes} process(es)", file=sys.stderr)
    rows, failed, scorer = [], {}, None
    if mine:
        predictor = _load_predictor(args, device)
        scorer = build_scorer(args, device=device)
        with ScoreWriter(shard_path(args.out, state.process_index), scorer.columns) as writer:
            rows, failed = evaluate_clips(source, mine, predictor, scorer, writer, job,
                                          position=state.process_index)
    state.wait_for_everyone()
    if state.num_processes > 1:  # the summary covers every process's clips
        rows = [r for part in gather_object([rows]) for r in part]
        failed = {c: why for part in gather_object([failed]) for c, why in part.items()}
    if state.is_main_process:
        merged = merge_shards(args.out) if (args.out / "shards").is_dir() else args.out / "scores.csv"
        if mine and scorer is not None:
            write_config(args.out / "scores.config.json", scorer,
                         {"checkpoint": args.checkpoint, "baseline": args.baseline, "clips": str(args.clips),
                          "split": args.split, "model": model, "run": args.run, "seed": args.seed,
                          "frames_size": args.frames_size, "settings": dict(args.settings),
                          "world_model": None if args.baseline else args.world_model})
        print_summary(rows, failed, merged)
    if state.num_processes > 1:
        # every rank leaves together and closes the group: a rank that exited while gloo's
        # threads still served the others was once aborted ("terminate called without an
        # active exception") on a loaded CI machine
        state.wait_for_everyone()
        if torch.distributed.is_initialized():
            torch.distributed.destroy_process_group()
    return 1 if failed else 0

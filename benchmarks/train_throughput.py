"""Training samples per second of the tiny preset on this machine's CPUs: today's trainer against
the new one, in one run, at the same batch, broken down into data, forward, backward and optimizer.

    nice -n 10 .venv/bin/python benchmarks/train_throughput.py [--steps 12] [--warmup 2] [--batch 4]
        [--episodes 2] [--variants today,...] [--compile] [--out docs/results/train_throughput]
    .venv/bin/python benchmarks/train_throughput.py --steps 2 --warmup 0 --episodes 1 \\
        --variants today,new        # smoke mode (the suite runs it)

Every variant is a ``Trainer`` (``dtwm_model.training.trainer``) built on the same synthetic clips, codec,
text encoder, statistics and initial weights; only its data path (``--windows``) or loop settings
(``TrainLevers``) differ, so each lever is measured alone on top of today's trainer and all
together as ``new``. The variants take their steps round-robin (round r: one step of each), so
load from other work on a shared machine falls on all of them alike; each figure is the median
over the ``--steps`` timed rounds after ``--warmup`` untimed ones, and each gain the median of the
per-round ratios (today's step time / the variant's), both with a 95 % bootstrap interval.

Variants: ``today`` (clip path, torch's per-parameter AdamW and EMA loops, torch's threads),
``foreach_adamw``, ``fused_adamw``, ``foreach_ema``, ``threads1`` (one intra-op thread: on an
oversubscribed machine OpenMP's spinning costs more than a second core gives), ``bf16`` (the
forward under ``torch.autocast("cpu", torch.bfloat16)``: bfloat16 matrix products where the CPU
has them; this one changes what a step computes, so it is a recipe lever), ``windows``
(sliding windows from the latent cache instead of cached clips), ``compile`` (``torch.compile``
of the transformer, with ``--compile``: its compile time is reported apart), and ``new``
(windows + ``TrainLevers.fast()``: foreach AdamW, foreach EMA and one thread while other work
holds the cores, ``TrainLevers.other_load``: what ``dtwm train`` now uses by default; the load
average is printed with the figures because the thread lever depends on it).
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import platform
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from dtwm_eval.stats import bootstrap_median

PARTS = ("data", "forward", "backward", "optimizer")
ALL_VARIANTS = ("today", "foreach_adamw", "fused_adamw", "foreach_ema", "threads1", "windows", "compile", "bf16",
                "new")


@dataclass
class Variant:
    name: str
    trainer: object
    threads: int
    times: dict = field(default_factory=lambda: {p: [] for p in PARTS + ("step",)})
    setup_s: float = 0.0


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=12, help="timed rounds (one step of every variant each)")
    p.add_argument("--warmup", type=int, default=2, help="untimed rounds first")
    p.add_argument("--batch", type=int, default=4, help="clips / windows per step (all variants)")
    p.add_argument("--episodes", type=int, default=2, help="synthetic episodes of the benchmark corpus")
    p.add_argument("--variants", default=",".join(v for v in ALL_VARIANTS if v != "compile"),
                   help=f"comma-separated subset of {','.join(ALL_VARIANTS)} (today is always run)")
    p.add_argument("--compile", action="store_true", help="add the torch.compile variant")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=None, help="write summary.json and summary.md here")
    args = p.parse_args(argv)
    names = [v for v in args.variants.split(",") if v]
    unknown = sorted(set(names) - set(ALL_VARIANTS))
    if unknown:
        p.error(f"--variants: unknown {unknown}; choose from {ALL_VARIANTS}")
    if args.compile and "compile" not in names:
        names.append("compile")
    if "compile" in names:  # compile what diffusers marks for the compiler (library_imports)
        os.environ.setdefault("DTWM_FULL_IMPORTS", "1")
    args.names = ["today"] + [v for v in names if v != "today"]
    if args.steps < 1 or args.warmup < 0 or args.batch < 1:
        p.error("--steps >= 1, --warmup >= 0, --batch >= 1")
    return args


def make_clips(work: Path, episodes: int, seed: int) -> Path:
    from dtwm_data.clips import build_clip_cache
    from dtwm_data.synth import SynthConfig, synthesize_corpus

    synthesize_corpus(work / "corpus", config=SynthConfig(episodes=episodes, seed=seed, frames=(150, 250)))
    build_clip_cache(work / "corpus", work / "clips", progress=False)
    return work / "clips"


def base_args(clips: Path, out: Path, batch: int, seed: int, windows: str = "clips"):
    """Today's trainer's options (the clip cache, torch's default loop settings)."""
    from dtwm_model.training.build import TrainOptions

    return TrainOptions(config="tiny", clips=clips, out=out, split="all", steps=10**6, batch_size=batch,
                        seed=seed, log_every=10**6, save_every=10**6, no_progress=True, windows=windows,
                        levers="default")


def build_variants(args, clips: Path, work: Path) -> list[Variant]:
    from dtwm_model.training.build import build_trainer, sliding_windows
    from dtwm_model.training.train_levers import TrainLevers
    from dtwm_model.training.trainer import Trainer

    default_threads = torch.get_num_threads()
    today = build_trainer(base_args(clips, work / "today", args.batch, args.seed))
    pristine = copy.deepcopy(today.raw_model)
    t0 = time.perf_counter()
    today.pre_encode(progress=False)
    variants = [Variant("today", today, default_threads, setup_s=time.perf_counter() - t0)]
    specs = {"foreach_adamw": (TrainLevers(adamw="foreach"), False), "fused_adamw": (TrainLevers(adamw="fused"), False),
             "foreach_ema": (TrainLevers(foreach_ema=True), False), "threads1": (TrainLevers(), False),
             "windows": (TrainLevers(), True), "compile": (TrainLevers(), False), "bf16": (TrainLevers(), False),
             "new": (TrainLevers.fast(), True)}
    ns = base_args(clips, work, args.batch, args.seed, windows="sliding")
    for name in args.names[1:]:
        levers, sliding = specs[name]
        windows = sliding_windows(ns, today.builder, today.store, today.clip_ids) if sliding else None
        tr = Trainer(today.cfg, copy.deepcopy(pristine), today.builder, today.text, today.store, today.clip_ids,
                     work / name, stats=today.stats, windows=windows, levers=levers)
        t0 = time.perf_counter()
        tr.pre_encode(progress=False)
        if name == "compile":
            tr.model = torch.compile(tr.model)
        threads = 1 if name == "threads1" else (0 if name == "new" else default_threads)  # 0: the levers' choice
        variants.append(Variant(name, tr, threads,
                                setup_s=time.perf_counter() - t0))
    return variants


def timed_step(v: Variant) -> dict:
    """One optimizer step of ``v.trainer`` (what ``Trainer.train_step`` does), timed by part."""
    tr = v.trainer
    torch.set_num_threads(v.threads or tr.levers.chosen_threads())
    t0 = time.perf_counter()
    tr.model.train()
    batch = tr.next_batch()
    text = tr.text(batch.prompts).to(tr.accelerator.device)
    t1 = time.perf_counter()
    autocast = (torch.autocast("cpu", dtype=torch.bfloat16) if v.name == "bf16"
                else tr.accelerator.autocast())
    with autocast:
        loss, _ = tr.objective(tr.model, batch, text, tr.generator)
    t2 = time.perf_counter()
    tr.accelerator.backward(loss)
    t3 = time.perf_counter()
    tr.apply_update()
    t4 = time.perf_counter()
    if not np.isfinite(float(loss.detach())):
        raise RuntimeError(f"variant {v.name}: non-finite loss")
    return {"data": t1 - t0, "forward": t2 - t1, "backward": t3 - t2, "optimizer": t4 - t3, "step": t4 - t0}


def summarise(variants: list[Variant], args) -> dict:
    rng = np.random.default_rng(args.seed)
    base = np.asarray(variants[0].times["step"])
    rows = []
    for v in variants:
        step = np.asarray(v.times["step"])
        sps = bootstrap_median(args.batch / step, rng)
        gain = bootstrap_median(base / step, rng)
        rows.append({"variant": v.name, "samples_per_s": sps[0], "samples_per_s_ci": sps[1:],
                     "gain_vs_today": gain[0], "gain_ci": gain[1:], "setup_s": round(v.setup_s, 2),
                     "threads": v.threads or "busy_threads rule",
                     **{f"{p}_ms": 1000 * float(np.median(v.times[p])) for p in PARTS + ("step",)}})
    return {"batch": args.batch, "timed_rounds": args.steps, "warmup_rounds": args.warmup,
            "episodes": args.episodes, "cpus": os.cpu_count(), "torch": torch.__version__,
            "python": platform.python_version(), "load_average": [round(x, 2) for x in os.getloadavg()],
            "rows": rows}


def render(summary: dict) -> str:
    lines = [f"batch {summary['batch']}, {summary['timed_rounds']} timed rounds after {summary['warmup_rounds']} "
             f"warm-up, {summary['cpus']} CPUs, load average at the end {summary['load_average']}, torch "
             f"{summary['torch']}", "",
             "| variant | samples/s [95% CI] | gain vs today [95% CI] | data ms | forward ms | backward ms | "
             "optimizer ms | step ms | setup s |", "|---|---|---|---|---|---|---|---|---|"]
    for r in summary["rows"]:
        lo, hi = r["samples_per_s_ci"]
        glo, ghi = r["gain_ci"]
        lines.append(f"| {r['variant']} | {r['samples_per_s']:.2f} [{lo:.2f}, {hi:.2f}] | {r['gain_vs_today']:.2f}x "
                     f"[{glo:.2f}, {ghi:.2f}] | {r['data_ms']:.1f} | {r['forward_ms']:.1f} | "
                     f"{r['backward_ms']:.1f} | {r['optimizer_ms']:.1f} | {r['step_ms']:.1f} | {r['setup_s']:.1f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    args = parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="dtwm_train_tp_") as tmp:
        work = Path(tmp)
        t0 = time.perf_counter()
        clips = make_clips(work, args.episodes, args.seed)
        print(f"corpus + clip cache: {time.perf_counter() - t0:.1f} s", flush=True)
        variants = build_variants(args, clips, work)
        print("setup (encode / compile) s: " + ", ".join(f"{v.name} {v.setup_s:.1f}" for v in variants), flush=True)
        for r in range(args.warmup + args.steps):
            steps = {}
            for v in variants:
                t = timed_step(v)
                steps[v.name] = t["step"]
                if r >= args.warmup:
                    for k, x in t.items():
                        v.times[k].append(x)
            print(f"round {r + 1}/{args.warmup + args.steps}{' (warm-up)' if r < args.warmup else ''}: "
                  + ", ".join(f"{n} {s:.2f} s" for n, s in steps.items()), flush=True)
        summary = summarise(variants, args)
    text = render(summary)
    print(text)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        (args.out / "summary.md").write_text("Command: `" + " ".join(["benchmarks/train_throughput.py"] + sys.argv[1:])
                                             + "`\n\n" + text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

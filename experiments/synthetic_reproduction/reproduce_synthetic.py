"""The paper's comparisons reproduced on the synthetic corpus, end to end, by one command.

    M=experiments.synthetic_reproduction.reproduce_synthetic
    python -m $M --out OUT --budget-steps 1200 --jobs 2 --threads 1      # the full plan, resumable
    python -m $M --out OUT --budget-steps 1200 --runs 2 --variant-runs 2
                                          # analyses the first two seeds (finished stages skipped)
    python -m $M --out smoke_out --variants dtwm control --runs 1 \\
        --budget-steps 20 --episodes 8 --eval-clips 4 --sample-steps 4                # smoke

Stages (each one skipped when it already finished, so an interrupted run resumes where it
stopped; a longer ``--budget-steps`` continues the trained runs from their checkpoints). An
evaluation's per-clip scores are recorded in ``<out>/scores`` when it ends: on a fresh machine
(the ``--work`` folder gone) a rerun skips the recorded evaluations and their trainings:

1. ``dtwm synth`` (``--synth-arg`` passes options of the world through) -> ``dtwm clips`` ->
   ``dtwm splits`` -> ``dtwm stats`` under ``--work``;
2. ``dtwm train`` with the tiny configuration on CPU, the same ``--budget-steps`` for every
   variant: ``--runs`` runs (default 5) of DTWM and of the capacity-matched control,
   ``--variant-runs`` (default 3) of touchworld, vtwm, feelworld, taxel_contact and
   contact_bit. Run r of every variant uses seed ``seed + r - 1`` for the initial weights and
   for the data order / K / timestep / noise draws, so runs are paired across variants (the
   paper's runs all start from one pretrained backbone); DTWM and the control go first, then the
   other variants, each seed by seed with a seed's evaluations (stage 3) queued right after its
   trainings, so an interrupted experiment already holds complete, paired, scored seeds (a rerun
   with a smaller ``--runs`` analyses them);
3. ``dtwm eval`` of every checkpoint on the held-out split (``session_heldout``, subsampled to
   ``--eval-clips`` by ``dtwm splits``); pathway_off is each DTWM checkpoint evaluated with
   ``--set tactile_scale=0``; every model uses evaluation seed 0 (the same noise per clip);
   DTWM's evaluations also score the prediction blurred (sigma 3, the paper's PSNR/SSIM check);
4. the touch strata of the held-out clips from their glove readings (``dtwm_eval.strata``:
   ``strata.csv``), ``dtwm tables`` on the per-clip scores (the paper's layouts, on all clips and
   per stratum) and the claims (``dtwm_eval.claims``: each in the paper's direction with its
   sentence, seed-paired and clip-paired, on all clips and on the touch-relevant stratum), the
   power of the DTWM - control comparison (``dtwm_eval.power``), into ``claims.{md,json}``.

``--out`` receives only small, committable files (what was run, every command, the manifest with
the wall time per stage, per-clip scores, strata, tables, claims, training logs; the README lists
them); corpus, clips and checkpoints stay under ``--work``. A hand-written ``SUPERSEDED.md`` in
``--out`` heads the regenerated README and claims. ``--analysis-only`` rebuilds the analysis from
``scores/`` (and ``strata.csv``) alone, with the settings recorded in ``manifest.json``.

LPIPS needs torchvision's ImageNet AlexNet weights (``--alexnet-weights``); without them the
scores use the eval suite's random-trunk stand-in (columns ``*_random_backbone``), which is a
random-feature perceptual distance and not LPIPS; every output says which one was used.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import shlex
import shutil
import sys
import threading
import time
from pathlib import Path

import numpy as np

from experiments.synthetic_reproduction.stage_runner import REPO, Runner, done_path, mark_done, run_jobs
from experiments.synthetic_reproduction.stage_runner import rel as _rel
from experiments.synthetic_reproduction.synthetic_settings import (  # noqa: F401 - the driver's names, for its callers too
    BLUR_SIGMA,
    EVAL_SPLIT,
    LABELS,
    PATHWAY_OFF,
    POWER_SEEDS,
    STRATUM_SPLITS,
    TRAINED_MANY,
    TRAINED_ONCE,
    VARIANTS,
    Settings,
)

MODULE = "experiments.synthetic_reproduction.reproduce_synthetic"  # run from the repository root: python -m MODULE
HELD_FRAME = "held_frame"  # dtwm eval --baseline: frame K held, no model
HELD_STAGE = f"eval/{HELD_FRAME}"


def _done(s: Settings, stage: str) -> Path:
    return done_path(s.work, stage)


def _mark(s: Settings, stage: str) -> None:
    mark_done(s.work, stage)


# ---------------------------------------------------------------------------------- data
def prepare_data(s: Settings, run: Runner) -> Path:
    """Corpus -> clip cache -> splits -> channel statistics; returns the clip cache."""
    corpus, clips = s.work / "corpus", s.work / "clips"
    if not _done(s, "synth").exists():
        run.dtwm(["synth", "--out", _rel(corpus), "--episodes", str(s.episodes), "--seed", str(s.seed),
                  "--frames-per-episode", s.frames_per_episode, *s.synth_args, "--overwrite"], "synth",
                 "synthetic corpus", redo=True)
        _mark(s, "synth")
    if not _done(s, "clips").exists():
        run.dtwm(["clips", "--corpus", _rel(corpus), "--out", _rel(clips), "--overwrite",
                  "--no-progress"], "clips", "49-frame clips", redo=True)
        _mark(s, "clips")
    if not _done(s, "splits").exists():
        run.dtwm(["splits", "--clips", _rel(clips), "--seed", str(s.seed),
                  "--session-heldout-max-clips", str(s.eval_clips)], "splits",
                 f"splits; the held-out split is subsampled to {s.eval_clips} clips", redo=True)
        run.dtwm(["stats", "--clips", _rel(clips), "--out", _rel(clips), "--no-progress"], "stats",
                 "channel statistics (train reads <clips>/channel_stats.json) and contact table",
                 redo=True)
        _mark(s, "splits")
    return clips


def variant_config(s: Settings, variant: str) -> Path:
    """The tiny DTWMConfig with ``variant`` as its tactile pathway, as a JSON file."""
    from dtwm_model.network.pipeline_config import DTWMConfig

    cfg = DTWMConfig.tiny()
    tactile = dataclasses.replace(cfg.model.tactile, variant=variant)
    cfg.model = dataclasses.replace(cfg.model, tactile=tactile)
    cfg.name = f"tiny-{variant}"
    path = s.work / "configs" / f"tiny-{variant}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    cfg.to_json(path)
    return path


# ------------------------------------------------------------------------------ training
def run_dir(s: Settings, variant: str, r: int) -> Path:
    return s.work / "runs" / variant / f"run{r}"


def trained_step(path: Path) -> int:
    """The step a finished checkpoint folder holds (0 when it holds none)."""
    f = path / "trainer_state.json"
    if not (f.is_file() and (path / "model.safetensors").is_file()):
        return 0
    return int(json.loads(f.read_text()).get("step", 0))


def latest_resumable(out: Path) -> Path | None:
    """The furthest checkpoint of a run (its final folder or an intermediate step-N)."""
    candidates = [out] + sorted((out / "checkpoints").glob("step-*"))
    with_state = [c for c in candidates if (c / "training_state" / "optimizer.pt").is_file()]
    return max(with_state, key=trained_step, default=None)


def training_tasks(s: Settings, run: Runner, clips: Path, seed_run: int,
                   trained: dict[tuple[str, int], threading.Event]) -> list:
    """The tasks training run ``seed_run`` of every variant. ``trained[(variant, run)]`` is set
    when that run's training has ended (at once when its checkpoint already holds the budget,
    or when every evaluation of it is recorded in ``<out>/scores``)."""
    steps, done = s.steps(), recorded(s)
    tasks = []
    for variant, r in s.trained():
        if r != seed_run:
            continue
        ended = trained.setdefault((variant, r), threading.Event())
        out = run_dir(s, variant, r)
        if trained_step(out) >= steps or scored(s, variant, r, done):
            ended.set()
            continue
        common = ["--clips", _rel(clips), "--out", _rel(out), "--steps", str(steps), "--no-progress"]
        resume = latest_resumable(out)
        note = f"{variant} run {r}: seed {s.run_seed(r)}"
        if resume is not None and trained_step(resume) > 0:
            args = ["train", "--resume", _rel(resume), *common]
            note += f" (resumed from step {trained_step(resume)})"
        else:
            args = ["train", "--config", _rel(variant_config(s, variant)), *common,
                    "--batch-size", str(s.batch_size), "--seed", str(s.run_seed(r))]

        def task(r=r, args=args, key=f"train/{variant}/run{r}", note=note, ended=ended):
            try:
                run.train(s.run_seed(r), args, key, note)
            finally:  # a failed training releases its evaluations too: they raise, not hang
                ended.set()

        tasks.append(task)
    return tasks


# ---------------------------------------------------------------------------- evaluation
RECORD = "recorded.json"  # <out>/scores/: the evaluations whose CSVs there count on resume


def fingerprint(s: Settings) -> dict:
    """The settings that decide the scores (not where they go or how many run at once), and
    the held-out clip list the corpus gave (a regenerated corpus must give the same clips)."""
    skip = ("out", "work", "jobs", "threads", "runs", "variant_runs", "variants")  # which, not how
    split = s.work / "clips" / "splits" / f"{EVAL_SPLIT}.txt"
    clips = hashlib.sha256(split.read_bytes()).hexdigest()[:16] if split.is_file() else None
    return {**{k: v for k, v in s.to_dict().items() if k not in skip}, "heldout_clips": clips}


def recorded(s: Settings) -> dict[str, str]:
    """Stage -> time of every evaluation whose per-clip CSV in ``<out>/scores`` was written by
    an experiment with these settings: a rerun on a fresh machine (the work folder gone) skips
    them, and the trainings whose every evaluation is recorded."""
    path = s.out / "scores" / RECORD
    if not path.is_file():
        return {}
    doc = json.loads(path.read_text())
    return doc["stages"] if doc.get("settings") == fingerprint(s) else {}


_record_lock = threading.Lock()


def record_scores(s: Settings, stage: str, src: Path, kept: Path) -> None:
    """Copy an evaluation's ``scores.csv`` to ``kept`` (in ``--out``) and record its stage."""
    with _record_lock:
        kept.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(src, kept)
        stages = {**recorded(s), stage: time.strftime("%Y-%m-%dT%H:%M:%S")}
        doc = {"settings": fingerprint(s), "stages": stages}
        (s.out / "scores" / RECORD).write_text(json.dumps(doc, indent=2, default=str) + "\n")


def eval_stage(s: Settings, model: str, r: int) -> str:
    return f"eval/step{s.steps()}/{model}/run{r}"


def scored(s: Settings, variant: str, r: int, done: dict[str, str]) -> bool:
    """Every evaluation of checkpoint (variant, r) is recorded in ``<out>/scores``."""
    stages = [eval_stage(s, m, rr) for m, v, rr, _ in s.evaluations() if (v, rr) == (variant, r)]
    return bool(stages) and all(st in done for st in stages)


def eval_dir(s: Settings, model: str, r: int) -> Path:
    return s.work / "eval" / f"step{s.steps()}" / model / f"run{r}"


def lpips_args(s: Settings) -> list[str]:
    if s.alexnet_weights:
        return ["--alexnet-weights", s.alexnet_weights]
    from dtwm_eval.lpips_metric import LPIPSWeightsMissing, find_alexnet_weights

    try:
        find_alexnet_weights(None)
        return []
    except LPIPSWeightsMissing:
        print("note: no AlexNet ImageNet weights; scoring with the random-trunk LPIPS stand-in "
              "(columns *_random_backbone)", file=sys.stderr)
        return ["--random-lpips-backbone"]


def evaluation_tasks(s: Settings, run: Runner, clips: Path, seed_run: int,
                     trained: dict[tuple[str, int], threading.Event]) -> list:
    """The tasks evaluating run ``seed_run`` of every model; each waits for its training's
    event and copies its per-clip scores to ``<out>/scores`` as soon as it ends, so a stopped
    experiment's finished evaluations are already in the committable folder."""
    lp, done = lpips_args(s), recorded(s)
    tasks = []
    for model, variant, r, extra in s.evaluations():
        out = eval_dir(s, model, r)
        stage = eval_stage(s, model, r)
        if r != seed_run or stage in done:
            continue
        settings = {**s.sampler_settings(), **extra}
        sets = [a for k, v in settings.items() for a in ("--set", f"{k}={json.dumps(v)}")]
        if s.blur_check and model == "dtwm":
            sets += ["--blur-sigmas", str(BLUR_SIGMA)]
        ckpt = run_dir(s, variant, r)
        args = ["eval", "--checkpoint", _rel(ckpt), "--clips", _rel(clips),
                "--split", EVAL_SPLIT, "--out", _rel(out), "--model", model, "--run", str(r),
                "--seed", str(s.eval_seed), "--threads", str(s.threads), *sets, *lp,
                # the protocol this experiment was recorded with: the model resolution
                "--frames-size", "model"]

        def task(args=args, stage=stage, note=f"{model} run {r}", out=out, ckpt=ckpt,
                 ended=trained[(variant, r)], kept=s.out / "scores" / f"{model}_run{r}.csv"):
            ended.wait()
            if not _done(s, stage).exists() and trained_step(ckpt) < s.steps():
                raise SystemExit(f"reproduce_synthetic: {stage}: {ckpt} did not reach {s.steps()} steps")
            evaluate_and_record(s, run, stage, args, note, out, kept)

        tasks.append(task)
    return tasks


def held_frame_task(s: Settings, run: Runner, clips: Path) -> list:
    """The held-frame forecast (frame K at the clip's resolution, no model) on the same clips
    with the same scorer, into ``<out>/baseline/held_frame.csv``: the floor every model is
    measured against (``claims.md``, "Against the held frame")."""
    if HELD_STAGE in recorded(s):
        return []
    out = s.work / "eval" / HELD_FRAME
    args = ["eval", "--baseline", HELD_FRAME, "--clips", _rel(clips), "--split", EVAL_SPLIT,
            "--out", _rel(out), "--threads", str(s.threads), *lpips_args(s)]
    return [lambda: evaluate_and_record(s, run, HELD_STAGE, args, "the held frame: frame K repeated, "
                                        "no model", out, held_frame_csv(s))]


def evaluate_and_record(s: Settings, run: Runner, stage: str, args: list[str], note: str, out: Path,
                        kept: Path) -> None:
    """``dtwm eval ARGS`` into ``out`` unless the stage is done, then its scores to ``kept``."""
    if not _done(s, stage).exists():
        run.dtwm(args, stage, note)
        _mark(s, stage)
    record_scores(s, stage, out / "scores.csv", kept)


def held_frame_csv(s: Settings) -> Path:
    return s.out / "baseline" / f"{HELD_FRAME}.csv"


def schedule(s: Settings, run: Runner, clips: Path) -> list:
    """Every training and evaluation: first DTWM and the control (the claim every other one
    leans on, and the one given the most seeds), then the other variants, each seed by seed:
    seed r's trainings, then its evaluations (pathway_off with DTWM's).

    ``run_jobs`` starts tasks in this order, so an evaluation only ever waits for a training
    that has already started; with ``--jobs 2`` the next trainings fill the cores while a seed's
    evaluations run, and with ``--jobs 1`` each seed is scored before the next one is trained.
    A stopped experiment therefore holds the most seeds of the main comparison."""
    trained: dict[tuple[str, int], threading.Event] = {}
    tasks = []
    main = (*TRAINED_MANY, PATHWAY_OFF)
    for group, runs in ((main, s.runs), (TRAINED_ONCE, s.variant_runs)):
        part = dataclasses.replace(s, variants=tuple(v for v in s.variants if v in group))
        for r in range(1, runs + 1):
            tasks += training_tasks(part, run, clips, r, trained)
            tasks += evaluation_tasks(part, run, clips, r, trained)
            if r == 1 and group is main:
                tasks += held_frame_task(s, run, clips)
    return tasks


def collect_scores(s: Settings, analysis_only: bool = False) -> list[Path]:
    """The per-clip CSVs of every evaluation of the experiment, ``<out>/scores/<model>_run<r>.csv``
    (each one copied there, and recorded, when its evaluation ended).

    With ``analysis_only`` the score files already in ``<out>/scores`` stand for evaluations
    whose work folder is gone (the committed per-clip CSVs are the experiment's record)."""
    done, paths = recorded(s), []
    for model, _, r, _ in s.evaluations():
        kept = s.out / "scores" / f"{model}_run{r}.csv"
        if kept.is_file() and (analysis_only or eval_stage(s, model, r) in done):
            paths.append(kept)
        else:
            raise SystemExit(f"reproduce_synthetic: {kept} missing (evaluation did not finish)")
    return paths


def table_spec(s: Settings) -> Path:
    """The TableSpec of our model names (the paper's layout, our variant names)."""
    spec = {
        "method": "dtwm", "baseline": "control", "others": ["touchworld", "vtwm", "feelworld"],
        "labels": LABELS, "compare_splits": {EVAL_SPLIT: "Held-out sessions", **STRATUM_SPLITS},
        "run_splits": {EVAL_SPLIT: "Held-out sessions", **STRATUM_SPLITS},
        "ablation": [["control", PATHWAY_OFF], ["contact_bit", "taxel_contact", "dtwm"]],
        "ablation_labels": {"control": "zeroed reading (vision-only baseline)",
                            "dtwm": "DTWM (ours, full reading)"},
    }
    path = s.out / "table_spec.json"
    path.write_text(json.dumps(spec, indent=2) + "\n")
    return path




def copy_side_files(s: Settings, clips: Path) -> None:
    logs = s.out / "training_logs"
    logs.mkdir(parents=True, exist_ok=True)
    for variant, r in s.trained():
        src = run_dir(s, variant, r) / "training_log.jsonl"
        if src.is_file():
            shutil.copy(src, logs / f"{variant}_run{r}.jsonl")
    for name in ("contact_table.md", "splits/summary.json"):
        if (clips / name).is_file():
            shutil.copy(clips / name, s.out / Path(name).name)



# ---------------------------------------------------------------------------------- main
def seeded_train(argv: list[str]) -> int:
    """``seeded-train --init-seed S -- train ARGS``: ``dtwm train`` with torch's global generator
    seeded first, so the tiny model's random initial weights are a function of the seed
    (``dtwm train`` itself seeds only the data, K, timestep and noise draws)."""
    import random

    import torch

    p = argparse.ArgumentParser(prog="reproduce_synthetic.py seeded-train")
    p.add_argument("--init-seed", type=int, required=True)
    p.add_argument("rest", nargs=argparse.REMAINDER)
    a = p.parse_args(argv)
    rest = a.rest[1:] if a.rest[:1] == ["--"] else a.rest
    if rest[:1] != ["train"]:
        raise SystemExit("seeded-train: expected '-- train ARGS'")
    torch.manual_seed(a.init_seed)
    np.random.seed(a.init_seed)
    random.seed(a.init_seed)
    from dtwm_ros.cli import main

    return main(rest)




# ------------------------------------------------------------------------------- analysis
def held_out_strata(s: Settings, clips: Path, ids: list[str]) -> dict[str, str] | None:
    """clip id -> stratum: from the clip cache's glove readings when it is there (written to
    ``strata.csv`` and ``strata/``), else from a committed ``strata.csv``; None without either."""
    from dtwm_eval import strata

    path = s.out / "strata.csv"
    if (clips / "manifest.json").is_file():
        found = strata.clip_cache_strata(clips, ids)
        if found:
            strata.write_strata(path, found)
    if not path.is_file():
        return None
    table = strata.read_strata(path)
    strata.write_split_lists(s.out / "strata", table)
    return table


def diagnostics(s: Settings) -> tuple[dict, list[str]]:
    """Weight norms and seed-paired training losses (``synthetic_diagnostics.run_diagnostics``)."""
    from experiments.synthetic_reproduction import synthetic_diagnostics as diag

    return diag.run_diagnostics(s.trained(), lambda v, r: run_dir(s, v, r), s.out / "training_logs")


def write_claims(s: Settings, table, strata_table: dict | None, effects: tuple[float, ...]) -> dict:
    from dtwm_eval.claims import analyse, column
    from dtwm_eval.scores import ScoreTable
    from dtwm_eval.strata import STRATA
    from experiments.synthetic_reproduction import synthetic_report as report
    from experiments.synthetic_reproduction.claims_report import claims_json, claims_markdown
    from experiments.synthetic_reproduction.paper_claims import GROUPS

    result = analyse(table, GROUPS, strata_table, EVAL_SPLIT, gap_group="DTWM beats the control",
                     gap_strata=STRATA)
    col = column(table, "lpips")
    extra, md_extra = diagnostics(s)
    run_means = {m: table.run_means(col, m, EVAL_SPLIT) for m in table.models()} if col else {}
    md = [*report.superseded(s.out), *report.claims_header(s, result["clips"], col, result["strata_counts"]),
          *claims_markdown(result, LABELS)]
    if col:
        md += report.run_means_lines(run_means, col, max(s.runs, s.variant_runs), LABELS)
    held = held_frame_csv(s)
    md += (report.held_frame_lines(table, ScoreTable.read([held]), EVAL_SPLIT, LABELS, strata_table)
           if held.is_file() else ["", "## Against the held frame", "", "Not scored in this run."])
    md += report.power_lines(table, effects, max(s.runs, POWER_SEEDS), strata_table) + md_extra
    (s.out / "claims.md").write_text("\n".join(md) + "\n")
    doc = {**claims_json(result), "primary_metric": col, "run_means": run_means, **extra}
    (s.out / "claims.json").write_text(json.dumps(doc, indent=2, default=float) + "\n")
    return result


def readme_flags(s: Settings) -> str:
    flags = (f"--out {_rel(s.out)} --work {_rel(s.work)} --episodes {s.episodes} --seed {s.seed} "
             f"--budget-steps {s.steps()} --runs {s.runs} --variant-runs {s.variant_runs} "
             f"--batch-size {s.batch_size} --eval-clips {s.eval_clips} --threads {s.threads}")
    if s.jobs != 1:
        flags += f" --jobs {s.jobs}"
    if tuple(s.variants) != VARIANTS:
        flags += " --variants " + " ".join(s.variants)
    flags += "".join(f" --synth-arg={shlex.quote(a)}" for a in s.synth_args)
    if s.sample_steps is not None:
        flags += f" --sample-steps {s.sample_steps}"
    if s.guidance is not None:
        flags += f" --guidance {s.guidance}"
    return flags + ("" if s.blur_check else " --no-blur-check")


def write_outputs(s: Settings, run: Runner, clips: Path, started: float, analysis_only: bool = False,
                  effects: tuple[float, ...] = (0.05, 0.25)) -> dict:
    from dtwm_eval.scores import ScoreTable
    from experiments.synthetic_reproduction import synthetic_report as report

    paths = collect_scores(s, analysis_only)
    table = ScoreTable.read(paths)
    strata_table = held_out_strata(s, clips, sorted({r["clip_id"] for r in table.rows}))
    spec = table_spec(s)
    lists = [a for name in STRATUM_SPLITS if strata_table
             for a in ("--split-list", f"{name}={_rel(s.out / 'strata' / f'{name}.txt')}")]
    run.dtwm(["tables", "--scores", *[_rel(p) for p in paths], "--out", _rel(s.out / "tables"),
              "--spec", _rel(spec), *lists], "tables",
             "the paper's table layouts, all clips and per stratum", redo=True)
    first = [p for p in paths if p.stem.endswith("_run1")]
    run.dtwm(["tables", "--scores", *[_rel(p) for p in first], "--out", _rel(s.out / "tables_run1"),
              "--spec", _rel(spec), *lists], "tables_run1",
             "the same layouts on run 1 of every model (one seed: variants trained once compare fairly)",
             redo=True)
    result = write_claims(s, table, strata_table, effects)
    copy_side_files(s, clips)
    if not (analysis_only and (s.out / "parameters.json").is_file()):  # counts of the trained code
        (s.out / "parameters.json").write_text(json.dumps(report.parameters_doc(), indent=2) + "\n")
    manifest = {"settings": s.to_dict(), "versions": report.versions(), "timings_s": run.timings,
                "wall_s": round(time.perf_counter() - started, 1),
                "finished": time.strftime("%Y-%m-%dT%H:%M:%S")}
    old = s.out / "manifest.json"
    if analysis_only and old.is_file():  # the experiment's own timings, wall time and versions stay
        prev = json.loads(old.read_text())
        keep = ("versions", "wall_s", "wall_note", "finished", "timings_s")
        manifest.update({k: prev[k] for k in keep if k in prev})
        manifest["analysis_rebuilt"] = {"at": time.strftime("%Y-%m-%dT%H:%M:%S"),
                                        "git_commit": report.versions().get("git_commit")}
    (s.out / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    (s.out / "README.md").write_text(report.run_readme(s, f"-m {MODULE}", readme_flags(s),
                                                       manifest["timings_s"], manifest.get("wall_note")))
    return result


# ---------------------------------------------------------------------------------- main
def parse_args(argv: list[str] | None = None) -> tuple[Settings, bool, tuple[float, ...]]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, required=True, help="results folder (small files only)")
    p.add_argument("--work", type=Path, default=None,
                   help="corpus, clips, checkpoints, predictions (default experiments/out/<out name>)")
    p.add_argument("--episodes", type=int, default=60, help="synthetic episodes (default 60)")
    p.add_argument("--seed", type=int, default=0, help="corpus / splits seed; run r uses seed + r - 1")
    p.add_argument("--budget-steps", type=int, default=None,
                   help="optimizer steps per run, every variant (default: the tiny preset's)")
    p.add_argument("--runs", type=int, default=5, help="runs of DTWM and of the control (default 5)")
    p.add_argument("--variant-runs", type=int, default=3, help="runs of every other variant (default 3)")
    p.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS, metavar="V",
                   help=f"models of the experiment (default all: {' '.join(VARIANTS)})")
    p.add_argument("--batch-size", type=int, default=2, help="clips per step (default 2, the paper's)")
    p.add_argument("--eval-clips", type=int, default=40, help="at most this many held-out clips evaluated")
    p.add_argument("--sample-steps", type=int, default=None, help="sampling steps (default 30)")
    p.add_argument("--guidance", type=float, default=None, help="guidance scale (default: the checkpoint's)")
    p.add_argument("--threads", type=int, default=2, help="CPU threads per command (default 2)")
    p.add_argument("--jobs", type=int, default=1,
                   help="trainings / evaluations at once (default 1; on 2 cores: --jobs 2 --threads 1)")
    p.add_argument("--alexnet-weights", default=None, help="alexnet-owt-7be5be79.pth for real LPIPS")
    p.add_argument("--frames-per-episode", default="150:400", help="synthetic episode length LO:HI")
    p.add_argument("--synth-arg", action="append", default=[], metavar="ARG",
                   help="an option passed to dtwm synth as is (repeatable, e.g. --synth-arg=--world=v2)")
    p.add_argument("--no-blur-check", action="store_true", help="do not score DTWM's prediction blurred")
    p.add_argument("--power-effects", type=float, nargs="+", default=[0.05, 0.25],
                   help="effects (share of the control's mean) of the power section (default 0.05 0.25)")
    p.add_argument("--analysis-only", action="store_true",
                   help="only rebuild strata, tables and claims from scores/ (settings from manifest.json)")
    a = p.parse_args(argv)
    out, work = a.out.resolve(), (a.work or REPO / "experiments" / "out" / a.out.name).resolve()
    effects = tuple(a.power_effects)
    try:
        if a.analysis_only and (out / "manifest.json").is_file():
            return Settings.from_manifest(out / "manifest.json", out, work), True, effects
        s = Settings(out=out, work=work, episodes=a.episodes, seed=a.seed, budget_steps=a.budget_steps,
                     runs=a.runs, variant_runs=a.variant_runs, variants=tuple(a.variants),
                     batch_size=a.batch_size, eval_clips=a.eval_clips, sample_steps=a.sample_steps,
                     guidance=a.guidance, threads=a.threads, jobs=a.jobs, alexnet_weights=a.alexnet_weights,
                     frames_per_episode=a.frames_per_episode, synth_args=tuple(a.synth_arg),
                     blur_check=not a.no_blur_check)
    except ValueError as e:
        p.error(str(e))
    return s, a.analysis_only, effects


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["seeded-train"]:
        return seeded_train(argv[1:])
    s, analysis_only, effects = parse_args(argv)
    started = time.perf_counter()
    s.out.mkdir(parents=True, exist_ok=True)
    s.work.mkdir(parents=True, exist_ok=True)
    run = Runner(s.out, s.work, s.threads, MODULE)
    run.record([], f"--- {time.strftime('%Y-%m-%dT%H:%M:%S')}: " + (
        "--analysis-only (strata, tables and claims rebuilt from the per-clip scores)"
        if analysis_only else f"{s.steps()} steps, {s.runs} runs of DTWM/control, {s.variant_runs} of the others"))
    clips = s.work / "clips" if analysis_only else prepare_data(s, run)
    if not analysis_only:
        run_jobs(schedule(s, run, clips), s.jobs)
    result = write_outputs(s, run, clips, started, analysis_only, effects)
    print(f"\n{(s.out / 'claims.md').read_text()}")
    n = sum(len(e["results"]) for g in result["groups"].values() for e in g)
    print(f"results: {s.out}; {n} claim rows checked")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The paper's comparisons reproduced on the synthetic corpus, end to end, by one command.

    python benchmarks/reproduce_synthetic.py --out docs/results/synthetic            # full
    python benchmarks/reproduce_synthetic.py --out /tmp/smoke --budget-steps 20 --runs 1 \\
        --episodes 10 --eval-clips 4 --sample-steps 4                                # smoke

Stages (each one skipped when it already finished, so an interrupted run resumes where it
stopped; a longer ``--budget-steps`` continues the trained runs from their checkpoints):

1. ``dtwm synth`` -> ``dtwm clips`` -> ``dtwm splits`` -> ``dtwm stats`` under ``--work``;
2. ``dtwm train`` with the tiny configuration on CPU: ``--runs`` runs of DTWM and of the
   capacity-matched control, one run of each other variant (touchworld, vtwm, feelworld,
   taxel_contact, contact_bit). Run r of every variant uses seed ``seed + r - 1`` for the
   initial weights and for the data order / K / timestep / noise draws, so runs are paired
   across variants (the paper's runs all start from one pretrained backbone);
3. ``dtwm eval`` of every checkpoint on the held-out split (``session_heldout``, subsampled to
   ``--eval-clips`` by ``dtwm splits``); pathway_off is each DTWM checkpoint evaluated with
   ``--set tactile_scale=0``; every model uses evaluation seed 0 (the same noise per clip);
4. ``dtwm tables`` on the per-clip scores (the paper's table layouts) and the claim checks
   (clip-paired bootstrap intervals, ``dtwm_eval.stats``) into ``claims.md`` / ``claims.json``.

``--out`` receives only small, committable files: ``README.md`` (what was run), ``commands.sh``
(every command, in order, exactly), ``manifest.json`` (settings, seeds, versions, timings),
``scores/*.csv`` (per-clip scores), ``table_spec.json``, ``tables/``, ``claims.{md,json}``,
``training_logs/``, ``contact_table.md`` (the planted contact/force statistics of the corpus)
and ``parameters.json``. Corpus, clips, checkpoints and evaluation shards stay under ``--work``.

LPIPS needs torchvision's ImageNet AlexNet weights (``--alexnet-weights``); without them the
scores use the eval suite's random-trunk stand-in (columns ``*_random_backbone``), which is a
random-feature perceptual distance and not LPIPS; every output says which one was used.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import shlex
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
TRAINED_MANY = ("dtwm", "control")  # trained --runs times
TRAINED_ONCE = ("touchworld", "vtwm", "feelworld", "taxel_contact", "contact_bit")
PATHWAY_OFF = "pathway_off"  # DTWM checkpoints evaluated with lambda = 0
EVAL_SPLIT = "session_heldout"
LABELS = {
    "dtwm": "DTWM (ours)", "control": "Vision-only baseline (control)", "touchworld": "TouchWorld",
    "vtwm": "VT-WM", "feelworld": "FeelWorld", "taxel_contact": "per-taxel contact, no force",
    "contact_bit": "one contact bit per hand", PATHWAY_OFF: "pathway disabled at inference",
}


# ------------------------------------------------------------------------------ settings
@dataclass
class Settings:
    """Everything that determines the experiment (written to ``manifest.json``)."""

    out: Path
    work: Path
    episodes: int = 60
    seed: int = 0
    budget_steps: int | None = None  # None: the tiny preset's max_steps
    runs: int = 3
    batch_size: int = 2
    eval_clips: int = 40
    sample_steps: int | None = None  # None: the sampler preset (30, the paper's)
    guidance: float | None = None  # None: the sampler preset (6.0)
    eval_seed: int = 0
    threads: int = 2
    alexnet_weights: str | None = None
    frames_per_episode: str = "150:400"

    def steps(self) -> int:
        if self.budget_steps is not None:
            return self.budget_steps
        from dtwm_model.pipeline_config import DTWMConfig

        return DTWMConfig.tiny().train.max_steps

    def run_seed(self, run: int) -> int:
        return self.seed + run - 1

    def trained(self) -> list[tuple[str, int]]:
        """(variant, run) of every training run, in training order."""
        many = [(v, r) for r in range(1, self.runs + 1) for v in TRAINED_MANY]
        return many + [(v, 1) for v in TRAINED_ONCE]

    def evaluations(self) -> list[tuple[str, str, int, dict]]:
        """(model name, trained variant, run, sampler settings) of every evaluation."""
        ev = [(v, v, r, {}) for v, r in self.trained()]
        ev += [(PATHWAY_OFF, "dtwm", r, {"tactile_scale": 0}) for r in range(1, self.runs + 1)]
        return ev

    def sampler_settings(self) -> dict:
        s = {}
        if self.sample_steps is not None:
            s["num_inference_steps"] = self.sample_steps
        if self.guidance is not None:
            s["guidance_scale"] = self.guidance
        return s

    def to_dict(self) -> dict:
        d = {k: (_rel(v) if isinstance(v, Path) else v) for k, v in dataclasses.asdict(self).items()}
        d["budget_steps"] = self.steps()
        return d


def _rel(path: Path) -> str:
    """A path relative to the repository when inside it (so recorded commands are portable)."""
    try:
        return str(Path(path).resolve().relative_to(REPO))
    except ValueError:
        return str(path)


# ------------------------------------------------------------------------------ commands
class Runner:
    """Runs commands in the repository root, records each one (``commands.sh``) and its time."""

    def __init__(self, s: Settings):
        self.s = s
        self.log_path = s.out / "commands.sh"
        # stage seconds accumulate over resumed sessions (kept with the work folder)
        self.timings_path = s.work / ".done" / "timings.json"
        self.timings: dict[str, float] = (json.loads(self.timings_path.read_text())
                                          if self.timings_path.is_file() else {})
        self.env = {**os.environ, "OMP_NUM_THREADS": str(s.threads), "MKL_NUM_THREADS": str(s.threads),
                    "PYTHONHASHSEED": "0"}

    def record(self, shown: list[str], note: str = "") -> None:
        with self.log_path.open("a") as f:
            if note:
                f.write(f"# {note}\n")
            if shown:
                f.write(f"OMP_NUM_THREADS={self.s.threads} {shlex.join(shown)}\n")

    def dtwm(self, args: list[str], key: str, note: str = "") -> None:
        """``dtwm <args>`` (run as ``python -m dtwm_ros.cli``), recorded as typed."""
        self._run([sys.executable, "-m", "dtwm_ros.cli", *args], ["dtwm", *args], key, note)

    def train(self, init_seed: int, args: list[str], key: str, note: str = "") -> None:
        """``dtwm train`` with the initial weights seeded (see ``seeded_train``)."""
        me = _rel(Path(__file__))
        cmd = [me, "seeded-train", "--init-seed", str(init_seed), "--", *args]
        self._run([sys.executable, *cmd], ["python", *cmd], key, note)

    def _run(self, argv: list[str], shown: list[str], key: str, note: str) -> None:
        self.record(shown, note)
        print(f"\n$ {shlex.join(shown)}", flush=True)
        t0 = time.perf_counter()
        proc = subprocess.run(argv, cwd=REPO, env=self.env)
        self.timings[key] = round(self.timings.get(key, 0.0) + time.perf_counter() - t0, 1)
        self.timings_path.parent.mkdir(parents=True, exist_ok=True)
        self.timings_path.write_text(json.dumps(self.timings, indent=2) + "\n")
        if proc.returncode != 0:
            self.record([], f"failed (exit {proc.returncode}); a rerun resumes here")
            raise SystemExit(f"reproduce_synthetic: stage {key!r} failed (exit {proc.returncode}): "
                             f"{shlex.join(shown)}")


def _done(s: Settings, stage: str) -> Path:
    return s.work / ".done" / stage


def _mark(s: Settings, stage: str) -> None:
    _done(s, stage).parent.mkdir(parents=True, exist_ok=True)
    _done(s, stage).write_text(time.strftime("%Y-%m-%dT%H:%M:%S") + "\n")


# ---------------------------------------------------------------------------------- data
def prepare_data(s: Settings, run: Runner) -> Path:
    """Corpus -> clip cache -> splits -> channel statistics; returns the clip cache."""
    corpus, clips = s.work / "corpus", s.work / "clips"
    if not _done(s, "synth").exists():
        run.dtwm(["synth", "--out", _rel(corpus), "--episodes", str(s.episodes), "--seed", str(s.seed),
                  "--frames-per-episode", s.frames_per_episode, "--overwrite"], "synth",
                 "synthetic corpus")
        _mark(s, "synth")
    if not _done(s, "clips").exists():
        run.dtwm(["clips", "--corpus", _rel(corpus), "--out", _rel(clips), "--overwrite",
                  "--no-progress"], "clips", "49-frame clips")
        _mark(s, "clips")
    if not _done(s, "splits").exists():
        run.dtwm(["splits", "--clips", _rel(clips), "--seed", str(s.seed),
                  "--session-heldout-max-clips", str(s.eval_clips)], "splits",
                 f"splits; the held-out split is subsampled to {s.eval_clips} clips")
        run.dtwm(["stats", "--clips", _rel(clips), "--out", _rel(clips), "--no-progress"], "stats",
                 "channel statistics (train reads <clips>/channel_stats.json) and contact table")
        _mark(s, "splits")
    return clips


def variant_config(s: Settings, variant: str) -> Path:
    """The tiny DTWMConfig with ``variant`` as its tactile pathway, as a JSON file."""
    from dtwm_model.pipeline_config import DTWMConfig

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


def train_all(s: Settings, run: Runner, clips: Path) -> None:
    steps = s.steps()
    for variant, r in s.trained():
        out = run_dir(s, variant, r)
        if trained_step(out) >= steps:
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
        run.train(s.run_seed(r), args, f"train/{variant}/run{r}", note)


# ---------------------------------------------------------------------------- evaluation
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


def eval_all(s: Settings, run: Runner, clips: Path) -> None:
    lp = lpips_args(s)
    for model, variant, r, extra in s.evaluations():
        out = eval_dir(s, model, r)
        stage = f"eval/step{s.steps()}/{model}/run{r}"
        if _done(s, stage).exists():
            continue
        settings = {**s.sampler_settings(), **extra}
        sets = [a for k, v in settings.items() for a in ("--set", f"{k}={json.dumps(v)}")]
        run.dtwm(["eval", "--checkpoint", _rel(run_dir(s, variant, r)), "--clips", _rel(clips),
                  "--split", EVAL_SPLIT, "--out", _rel(out), "--model", model, "--run", str(r),
                  "--seed", str(s.eval_seed), "--threads", str(s.threads), *sets, *lp],
                 stage, f"{model} run {r}")
        _mark(s, stage)


def collect_scores(s: Settings) -> list[Path]:
    """Copy every evaluation's per-clip ``scores.csv`` to ``<out>/scores/<model>_run<r>.csv``."""
    dest = s.out / "scores"
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    paths = []
    for model, _, r, _ in s.evaluations():
        src = eval_dir(s, model, r) / "scores.csv"
        if not src.is_file():
            raise SystemExit(f"reproduce_synthetic: {src} missing (evaluation did not finish)")
        paths.append(Path(shutil.copy(src, dest / f"{model}_run{r}.csv")))
    return paths


def table_spec(s: Settings) -> Path:
    """The TableSpec of our model names (the paper's layout, our variant names)."""
    spec = {
        "method": "dtwm", "baseline": "control", "others": ["touchworld", "vtwm", "feelworld"],
        "labels": LABELS, "compare_splits": {EVAL_SPLIT: "Held-out sessions"},
        "run_splits": {EVAL_SPLIT: "Held-out sessions"},
        "ablation": [["control", PATHWAY_OFF], ["contact_bit", "taxel_contact", "dtwm"]],
        "ablation_labels": {"control": "zeroed reading (vision-only baseline)",
                            "dtwm": "DTWM (ours, full reading)"},
    }
    path = s.out / "table_spec.json"
    path.write_text(json.dumps(spec, indent=2) + "\n")
    return path


# -------------------------------------------------------------------------------- claims
def metric_names(table) -> dict[str, str | None]:
    """Column of the full-frame and hand-crop perceptual error and its horizon prefix."""
    for suffix in ("", "_random_backbone"):
        if table.has("lpips" + suffix):
            return {"full": "lpips" + suffix, "hand": "lpips_hand" + suffix,
                    "w16": "lpips_w16" + suffix, "suffix": suffix}
    return {"full": None, "hand": None, "w16": None, "suffix": None}


def verdict(ci, sign: int) -> str:
    """``sign`` -1: the claim is 'A - B < 0'; +1: 'A - B > 0'."""
    if not np.isfinite(ci.mean):
        return "not testable"
    right = ci.mean * sign > 0
    if right and ci.excludes_zero():
        return "reproduced"
    if right:
        return "same direction, interval includes zero"
    return "opposite, interval excludes zero" if ci.excludes_zero() else "not reproduced"


def _interval(diff: np.ndarray):
    from dtwm_eval import stats

    return stats.mean_difference_ci(diff)


def seed_paired(table, a: str, b: str, split: str):
    """(table with a's and b's rows of their common runs only, the common runs).

    Run r of every variant starts from the same seed, and with a randomly initialised tiny
    backbone the seed moves every model's score far more than the variant does. Averaging
    DTWM over runs 1-3 against a variant trained once (run 1) would compare seeds, not
    variants, so a difference uses only the runs both models have."""
    from dtwm_eval.scores import ScoreTable

    common = sorted(set(table.runs(a, split)) & set(table.runs(b, split)))
    rows = [r for r in table.rows if r["model"] not in (a, b) or r["run"] in common]
    return ScoreTable(rows), common


def diff_claim(table, name: str, col: str | None, a: str, b: str, sign: int, split: str) -> dict:
    """Clip-paired mean of a - b over their common runs (per-clip scores averaged over those
    runs first), with its interval."""
    from dtwm_eval import stats

    if col is None or a not in table.models() or b not in table.models():
        return {"claim": name, "a": a, "b": b, "metric": col, "verdict": "not testable"}
    table, runs = seed_paired(table, a, b, split)
    _, va, vb = stats.paired(table.per_clip(col, a, split), table.per_clip(col, b, split))
    ci = _interval(va - vb)
    return {"claim": name, "a": a, "b": b, "metric": col, "mean_a": float(va.mean()) if len(va) else None,
            "mean_b": float(vb.mean()) if len(vb) else None, "diff": ci.mean, "low": ci.low,
            "high": ci.high, "n": ci.n, "runs": [str(r) for r in runs],
            "expected": "a < b" if sign < 0 else "a > b", "verdict": verdict(ci, sign)}


def horizon_claim(table, cols: dict, split: str) -> dict:
    """Per-frame gap (control - DTWM) after the first chunk minus the gap within it, per clip.

    First chunk = the first 16 predicted frames (cumulative window w16); later = frames 17..36,
    recovered from the cumulative means as (36 m_36 - 16 m_16) / 20."""
    from dtwm_eval import stats

    name = "gap grows over the horizon (later chunks vs the first)"
    if cols["full"] is None or not table.has(cols["w16"]) or not {"control", "dtwm"} <= set(table.models()):
        return {"claim": name, "verdict": "not testable"}
    table, runs = seed_paired(table, "control", "dtwm", split)
    per = {}
    for m in ("control", "dtwm"):
        full, w16 = table.per_clip(cols["full"], m, split), table.per_clip(cols["w16"], m, split)
        per[m] = ({c: w16[c] for c in w16}, {c: (36 * full[c] - 16 * w16[c]) / 20 for c in full if c in w16})
    ids, c1, d1 = stats.paired(per["control"][0], per["dtwm"][0])
    _, c2, d2 = stats.paired({c: per["control"][1][c] for c in ids}, {c: per["dtwm"][1][c] for c in ids})
    first, later = c1 - d1, c2 - d2
    ci = _interval(later - first)
    ratio = float(later.mean() / first.mean()) if first.mean() != 0 else float("nan")
    # growth of a gap that favours the control is no support for the claim
    v = verdict(ci, +1) if later.mean() > 0 else "not reproduced (DTWM not ahead after the first chunk)"
    return {"claim": name, "a": "later gap", "b": "first-chunk gap", "metric": cols["full"],
            "gap_first_chunk": float(first.mean()), "gap_later": float(later.mean()), "ratio": ratio,
            "diff": ci.mean, "low": ci.low, "high": ci.high, "n": ci.n, "expected": "a > b",
            "runs": [str(r) for r in runs], "verdict": v}


def run_means(table, col: str | None, split: str) -> dict:
    if col is None:
        return {}
    return {m: table.run_means(col, m, split) for m in table.models()}


def analyse(t, split: str = EVAL_SPLIT) -> dict:
    """Every claim of the issue, from the per-clip scores (a ``ScoreTable``)."""
    c = metric_names(t)
    full, hand = c["full"], c["hand"]
    claims = [
        diff_claim(t, "DTWM lower full-frame error than the control", full, "dtwm", "control", -1, split),
        diff_claim(t, "DTWM lower hand-crop error than the control", hand, "dtwm", "control", -1, split),
        horizon_claim(t, c, split),
        diff_claim(t, "contact bit worse than per-taxel contact", full, "contact_bit", "taxel_contact", +1, split),
        diff_claim(t, "per-taxel contact worse than the full reading", full, "taxel_contact", "dtwm", +1, split),
        diff_claim(t, "pathway off worse than DTWM", full, PATHWAY_OFF, "dtwm", +1, split),
        diff_claim(t, "pathway off better than the control", full, PATHWAY_OFF, "control", -1, split),
    ]
    claims += [diff_claim(t, f"DTWM lower full-frame error than {LABELS[o]}", full, "dtwm", o, -1, split)
               for o in ("touchworld", "vtwm", "feelworld")]
    claims += [diff_claim(t, "DTWM higher PSNR than the control (secondary, pixel metric)", "psnr",
                          "dtwm", "control", +1, split)]
    return {"metric": c, "split": split, "claims": claims, "run_means": run_means(t, full, split),
            "clips": len({r["clip_id"] for r in t.rows})}


# ------------------------------------------------------------------------------- writing
def _fmt(v, digits=4) -> str:
    """Signed fixed point; values too small for ``digits`` in scientific notation."""
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "n/a"
    if not isinstance(v, float):
        return str(v)
    return f"{v:+.2e}" if 0 < abs(v) < 0.5 * 10.0 ** -digits else f"{v:+.{digits}f}"


def claims_markdown(s: Settings, result: dict) -> str:
    m = result["metric"]
    random = m["suffix"] == "_random_backbone"
    lines = [f"# Claims on the synthetic corpus ({s.steps()} training steps per run)", ""]
    if s.steps() < 500:
        lines += [f"**Smoke run: {s.steps()} steps per run. The numbers below test the pipeline, "
                  "not the claims.**", ""]
    lines += [f"Split `{result['split']}`, {result['clips']} clips; runs: DTWM and control {s.runs} each, "
              "every other variant 1; pathway_off = each DTWM checkpoint at lambda = 0. "
              "Differences are clip-paired (per-clip scores averaged over runs first), 95% "
              "bootstrap intervals (20,000 resamples, seed 0), as in the paper's protocol, and "
              "seed-paired: each difference uses only the runs both models have (column *runs*; "
              "run r of every variant starts from seed r - 1, and the seed of the randomly "
              "initialised tiny backbone moves a score more than the variant does).", ""]
    if result["clips"] < 20:
        lines += [f"**Only {result['clips']} clips: the intervals below are not informative.**", ""]
    if random:
        lines += ["**Metric caveat:** no ImageNet AlexNet weights were available, so `lpips*` here is the "
                  "evaluation suite's random-trunk stand-in (`*_random_backbone`): a random-feature "
                  "perceptual distance with LPIPS's calibrated head, *not* LPIPS. Rerun with "
                  "`--alexnet-weights` for LPIPS.", ""]
    lines += ["| claim | A − B | metric | runs | A | B | A − B [95% CI] | clips | verdict |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for c in result["claims"]:
        if "diff" not in c:
            lines.append(f"| {c['claim']} | | {c.get('metric') or 'n/a'} | | | | | | {c['verdict']} |")
            continue
        a = c.get("mean_a", c.get("gap_later"))
        b = c.get("mean_b", c.get("gap_first_chunk"))
        ci = f"{_fmt(c['diff'])} [{_fmt(c['low'])}, {_fmt(c['high'])}]"
        runs = ", ".join(c.get("runs", [])) or "all"
        lines.append(f"| {c['claim']} | {c['a']} − {c['b']} | {c['metric']} | {runs} | {_fmt(a)} | "
                     f"{_fmt(b)} | {ci} | {c['n']} | {c['verdict']} |")
    hz = next((c for c in result["claims"] if c["claim"].startswith("gap grows")), {})
    if "ratio" in hz:
        lines += ["", f"Horizon: the per-frame gap (control − DTWM) is {_fmt(hz['gap_first_chunk'])} within the "
                  f"first chunk (predicted frames 1-16) and {_fmt(hz['gap_later'])} after it (17-36); "
                  f"ratio {hz['ratio']:.2f} (the paper: about 4 on held-out episodes)."]
    lines += ["", f"## Mean {m['full']} of each run", "", "| model | " + " | ".join(
        f"run {r}" for r in range(1, s.runs + 1)) + " |", "| --- |" + " --- |" * s.runs]
    for model, runs in result["run_means"].items():
        cells = [_fmt(runs.get(str(r)), 4).lstrip("+") if str(r) in runs else "" for r in range(1, s.runs + 1)]
        lines.append(f"| {LABELS.get(model, model)} | " + " | ".join(cells) + " |")
    lines += ["", "Verdicts: *reproduced* = the interval excludes zero in the paper's direction; *same "
              "direction, interval includes zero* = the sign agrees but the data cannot tell; *not "
              "reproduced* = the sign disagrees; *opposite, interval excludes zero* = the synthetic "
              "world contradicts the claim.", ""]
    return "\n".join(lines)


def parameters_doc() -> dict:
    """Tactile parameters per variant at tiny and full size (meta device), with the paper's."""
    from dtwm_model.commands.model_info import PAPER_TACTILE, tactile_by_variant
    from dtwm_model.config import ModelConfig

    doc = {cfg: tactile_by_variant(ModelConfig.preset(cfg)) for cfg in ("tiny", "full")}
    return {**doc, "paper_full": PAPER_TACTILE}


def versions() -> dict:
    import diffusers
    import torch

    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True,
                                text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = None
    return {"python": platform.python_version(), "torch": torch.__version__,
            "diffusers": diffusers.__version__, "numpy": np.__version__, "platform": platform.platform(),
            "cpus": os.cpu_count(), "git_commit": commit}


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


def run_readme(s: Settings) -> str:
    me = _rel(Path(__file__))
    flags = (f"--out {_rel(s.out)} --work {_rel(s.work)} --episodes {s.episodes} --seed {s.seed} "
             f"--budget-steps {s.steps()} --runs {s.runs} --batch-size {s.batch_size} "
             f"--eval-clips {s.eval_clips} --threads {s.threads}")
    if s.sample_steps is not None:
        flags += f" --sample-steps {s.sample_steps}"
    if s.guidance is not None:
        flags += f" --guidance {s.guidance}"
    return "\n".join([
        f"# Synthetic-corpus reproduction ({s.steps()} steps per run)", "",
        "Made by one command (resumable; rerunning skips what is finished):", "",
        f"    python {me} {flags}", "",
        "Every command it ran, in order and exactly, is in `commands.sh`; settings, seeds, versions "
        "and stage timings in `manifest.json`.", "",
        f"- seeds: corpus and splits {s.seed}; run r of every variant {s.seed} + r - 1 (initial "
        f"weights and data/K/noise draws); evaluation noise {s.eval_seed} for every model; "
        "bootstrap 0;",
        "- `claims.md` / `claims.json`: the issue's claims with clip-paired intervals and verdicts;",
        "- `tables/`: `dtwm tables --spec table_spec.json` on `scores/*.csv` (the paper's layouts; "
        "models averaged over their runs); `tables_run1/`: the same on run 1 of every model;",
        "- `NOTES.md` (written by hand after a run, when present): the reading of the results; "
        "`followup/`: `benchmarks/synthetic_followup.py`'s checks, when run;",
        "- `scores/<model>_run<r>.csv`: per-clip scores of each evaluation;",
        "- `training_logs/`, `contact_table.md` (the corpus's planted contact/force statistics), "
        "`summary.json` (split counts), `parameters.json` (tactile parameters per variant).", ""])


def diagnostics(s: Settings, clips: Path, t, result: dict) -> list[str]:
    """Adds the stratified gap, the pathways' weight norms and the seed-paired training loss to
    ``result`` (``t``: the ``ScoreTable`` the claims used); returns markdown."""
    import synthetic_diagnostics as diag

    col = result["metric"]["full"]
    ids = sorted({r["clip_id"] for r in t.rows})
    result["strata"] = diag.stratum_gaps(t, col, EVAL_SPLIT, diag.clip_strata(clips, ids))
    usage = {f"{v} run {r}": diag.pathway_usage(run_dir(s, v, r)) for v, r in s.trained()
             if (run_dir(s, v, r) / "model.safetensors").is_file()}
    result["pathway_weight_norms"] = usage
    losses = {}
    for v, r in s.trained():
        a, b = run_dir(s, v, r) / "training_log.jsonl", run_dir(s, "dtwm", r) / "training_log.jsonl"
        if v != "dtwm" and a.is_file() and b.is_file():
            row = diag.paired_training_loss(a, b)
            losses[f"{v} − dtwm, run {r}"] = row and {**row, "run": r}
    result["training_loss_paired"] = losses
    return ((diag.strata_markdown(result["strata"], col, usage) if col else [])
            + diag.loss_markdown(losses))


def write_outputs(s: Settings, run: Runner, clips: Path, started: float,
                  analysis_only: bool = False) -> dict:
    from dtwm_eval.scores import ScoreTable

    paths = collect_scores(s)
    spec = table_spec(s)
    run.dtwm(["tables", "--scores", *[_rel(p) for p in paths], "--out", _rel(s.out / "tables"),
              "--spec", _rel(spec)], "tables", "the paper's table layouts")
    first = [p for p in paths if p.stem.endswith("_run1")]
    run.dtwm(["tables", "--scores", *[_rel(p) for p in first], "--out", _rel(s.out / "tables_run1"),
              "--spec", _rel(spec)], "tables_run1",
             "the same layouts on run 1 of every model (one seed: variants trained once compare fairly)")
    table = ScoreTable.read(paths)
    result = analyse(table)
    extra = diagnostics(s, clips, table, result)
    (s.out / "claims.json").write_text(json.dumps(result, indent=2, default=float) + "\n")
    (s.out / "claims.md").write_text(claims_markdown(s, result) + "\n".join(extra) + "\n")
    copy_side_files(s, clips)
    if not (analysis_only and (s.out / "parameters.json").is_file()):  # counts of the trained code
        (s.out / "parameters.json").write_text(json.dumps(parameters_doc(), indent=2) + "\n")
    (s.out / "README.md").write_text(run_readme(s))
    manifest = {"settings": s.to_dict(), "versions": versions(), "timings_s": run.timings,
                "wall_s": round(time.perf_counter() - started, 1),
                "finished": time.strftime("%Y-%m-%dT%H:%M:%S")}
    old = s.out / "manifest.json"
    if analysis_only and old.is_file():  # the experiment's own wall time and versions stay
        prev = json.loads(old.read_text())
        manifest.update({k: prev[k] for k in ("versions", "wall_s", "wall_note", "finished") if k in prev})
        manifest["analysis_rebuilt"] = {"at": time.strftime("%Y-%m-%dT%H:%M:%S"),
                                        "git_commit": versions().get("git_commit")}
    (s.out / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    return result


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


def parse_args(argv: list[str] | None = None) -> tuple[Settings, bool]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, required=True, help="results folder (small files only)")
    p.add_argument("--work", type=Path, default=None,
                   help="corpus, clips, checkpoints, predictions (default benchmarks/out/<out name>)")
    p.add_argument("--episodes", type=int, default=60, help="synthetic episodes (default 60)")
    p.add_argument("--seed", type=int, default=0, help="corpus / splits seed; run r uses seed + r - 1")
    p.add_argument("--budget-steps", type=int, default=None,
                   help="optimizer steps per run (default: the tiny preset's, 3000)")
    p.add_argument("--runs", type=int, default=3, help="runs of DTWM and of the control (default 3)")
    p.add_argument("--batch-size", type=int, default=2, help="clips per step (default 2, the paper's)")
    p.add_argument("--eval-clips", type=int, default=40,
                   help="at most this many held-out clips evaluated (default 40: all of them at 60 episodes)")
    p.add_argument("--sample-steps", type=int, default=None, help="sampling steps (default 30)")
    p.add_argument("--guidance", type=float, default=None, help="guidance scale (default 6.0)")
    p.add_argument("--threads", type=int, default=2, help="CPU threads per command (default 2)")
    p.add_argument("--alexnet-weights", default=None, help="alexnet-owt-7be5be79.pth for real LPIPS")
    p.add_argument("--frames-per-episode", default="150:400", help="synthetic episode length LO:HI")
    p.add_argument("--analysis-only", action="store_true",
                   help="only rebuild scores/, tables/ and claims from finished evaluations")
    a = p.parse_args(argv)
    if a.runs < 1 or a.eval_clips < 2 or a.episodes < 4:
        p.error("need --runs >= 1, --eval-clips >= 2, --episodes >= 4")
    work = a.work or REPO / "benchmarks" / "out" / a.out.name
    return Settings(out=a.out.resolve(), work=work.resolve(), episodes=a.episodes, seed=a.seed,
                    budget_steps=a.budget_steps, runs=a.runs, batch_size=a.batch_size,
                    eval_clips=a.eval_clips, sample_steps=a.sample_steps, guidance=a.guidance,
                    threads=a.threads, alexnet_weights=a.alexnet_weights,
                    frames_per_episode=a.frames_per_episode), a.analysis_only


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["seeded-train"]:
        return seeded_train(argv[1:])
    s, analysis_only = parse_args(argv)
    started = time.perf_counter()
    s.out.mkdir(parents=True, exist_ok=True)
    s.work.mkdir(parents=True, exist_ok=True)
    run = Runner(s)
    run.record([], f"--- {time.strftime('%Y-%m-%dT%H:%M:%S')}: " + (
        "--analysis-only (scores, tables and claims rebuilt from the finished evaluations)"
        if analysis_only else f"{s.steps()} steps, {s.runs} runs"))
    clips = s.work / "clips" if analysis_only else prepare_data(s, run)
    if not analysis_only:
        train_all(s, run, clips)
        eval_all(s, run, clips)
    result = write_outputs(s, run, clips, started, analysis_only)
    print(f"\n{(s.out / 'claims.md').read_text()}")
    print(f"results: {s.out}; {len(result['claims'])} claims checked")
    return 0


if __name__ == "__main__":
    sys.exit(main())

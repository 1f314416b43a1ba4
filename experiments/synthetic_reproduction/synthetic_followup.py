"""Follow-up checks of a finished synthetic reproduction: why DTWM and the control differ.

    python -m experiments.synthetic_reproduction.synthetic_followup \\
        --work experiments/out/synthetic_v2 --out FOLLOWUP_OUT --runs 2 3 --limit 15

For each listed run r it evaluates DTWM run r and control run r (same seed) under conditions
the main experiment does not cover, with the main experiment's sampler settings otherwise:

- ``train``: on training clips (``followup_train``: ``--limit`` clips spread evenly over
  ``splits/train.txt``, written into the work folder's clip cache). DTWM ahead on training clips but behind on
  held-out ones means its reading helps it recall the training clips rather than predict;
- ``training_episodes``: on the 8 unseen clips of training episodes (the training tasks and
  scenes, clips not trained on): between the two, it separates recall from a scene shift;
- ``sigma1.8``: on the held-out clips with the training footprint width (1.8 latent cells)
  instead of the evaluation width (3.0), in case the wider evaluation footprint is what hurts;
- ``lambda0``: both pathways off at inference (DTWM's is the main run's pathway_off): does
  injecting anything at inference hurt, or only DTWM's reading?
- ``guidance6``: the paper's guidance 6.0 instead of the tiny checkpoint's 1.0 (a later
  ``--set`` wins, so this overrides the common 1.0).

Writes ``<out>/<condition>/<model>_run<r>.csv`` (per-clip scores), ``<out>/commands.sh`` and
``<out>/followup.md`` (clip-paired DTWM - control per condition and run, with the main
experiment's held-out numbers beside them). Resumable: an evaluation with scores is skipped.
"""

from __future__ import annotations

import argparse
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
CONDITIONS = {"train": ("followup_train", []), "training_episodes": ("training_episodes", []),
              "sigma1.8": ("session_heldout", ["--set", "footprint_sigma=1.8"]),
              "lambda0": ("session_heldout", ["--set", "tactile_scale=0"]),
              "guidance6": ("session_heldout", ["--set", "guidance_scale=6.0"])}
COMMON = ["--seed", "0", "--threads", "2", "--set", "guidance_scale=1.0", "--random-lpips-backbone"]
METRIC = "lpips_random_backbone"


def write_train_sample(work: Path, limit: int) -> None:
    """Every k-th training clip, so the sample spans the training episodes."""
    splits = work / "clips" / "splits"
    ids = [line for line in (splits / "train.txt").read_text().split() if line]
    step = max(1, len(ids) // limit)
    (splits / "followup_train.txt").write_text("\n".join(ids[::step][:limit]) + "\n")


def evaluate(work: Path, out: Path, cond: str, model: str, run: int, limit: int) -> Path:
    split, extra = CONDITIONS[cond]
    dest = out / cond / f"{model}_run{run}.csv"
    if dest.is_file():
        return dest
    shard = work / "followup" / cond / model / f"run{run}"
    args = ["eval", "--checkpoint", str((work / "runs" / model / f"run{run}").relative_to(REPO)),
            "--clips", str((work / "clips").relative_to(REPO)), "--split", split,
            "--out", str(shard.relative_to(REPO)), "--model", model, "--run", str(run),
            "--limit", str(limit), *COMMON, *extra]
    with (out / "commands.sh").open("a") as f:
        f.write(f"OMP_NUM_THREADS=2 dtwm {shlex.join(args)}\n")
    print(f"$ dtwm {shlex.join(args)}", flush=True)
    subprocess.run([sys.executable, "-m", "dtwm_ros.cli", *args], cwd=REPO, check=True)
    dest.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(shard / "scores.csv", dest)
    return dest


def read(path: Path) -> dict[str, float]:
    """clip id -> score of the one model / run a follow-up score file holds."""
    from dtwm_eval.scores import ScoreTable

    t = ScoreTable.read([path])
    (model,) = t.models()
    return t.per_clip(METRIC, model)


def paired(a: dict[str, float], b: dict[str, float]) -> dict:
    from dtwm_eval import stats

    _, va, vb = stats.paired(a, b)
    ci = stats.mean_difference_ci(va - vb)
    return {"n": ci.n, "dtwm": float(va.mean()), "control": float(vb.mean()), "diff": ci.mean,
            "low": ci.low, "high": ci.high, "dtwm_better": float((va < vb).mean())}


def report(work: Path, out: Path, runs: list[int]) -> str:
    lines = ["# Follow-up: DTWM − control under other conditions", "",
             f"`{METRIC}`, clip-paired DTWM − control (negative = DTWM better), same seed per run; "
             "`held-out (main)` is the main experiment's evaluation of the same checkpoints.", "",
             "| condition | run | clips | DTWM | control | DTWM − control [95% CI] | share DTWM better |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in runs:
        rows = []
        step_dirs = sorted((work / "eval").glob("step*"), key=lambda d: int(d.name[4:]))
        if step_dirs:  # the furthest-trained evaluation of the main experiment
            src = {m: step_dirs[-1] / m / f"run{r}" / "scores.csv" for m in ("dtwm", "control")}
            if all(p.is_file() for p in src.values()):
                rows.append(("held-out (main)", paired(read(src["dtwm"]), read(src["control"]))))
        for cond in CONDITIONS:
            a, b = out / cond / f"dtwm_run{r}.csv", out / cond / f"control_run{r}.csv"
            if a.is_file() and b.is_file():
                rows.append((cond, paired(read(a), read(b))))
        for name, p in rows:
            lines.append(f"| {name} | {r} | {p['n']} | {p['dtwm']:.4f} | {p['control']:.4f} | "
                         f"{p['diff']:+.4f} [{p['low']:+.4f}, {p['high']:+.4f}] | "
                         f"{p['dtwm_better']:.2f} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--work", type=Path, default=REPO / "experiments" / "out" / "synthetic")
    p.add_argument("--out", type=Path, default=REPO / "docs" / "results" / "synthetic" / "followup")
    p.add_argument("--runs", type=int, nargs="+", default=[2, 3])
    p.add_argument("--limit", type=int, default=15, help="clips per evaluation")
    p.add_argument("--conditions", nargs="+", default=list(CONDITIONS), choices=list(CONDITIONS))
    a = p.parse_args(argv)
    work, out = a.work.resolve(), a.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    write_train_sample(work, a.limit)
    for cond in a.conditions:
        for r in a.runs:
            for model in ("dtwm", "control"):
                evaluate(work, out, cond, model, r, a.limit)
    text = report(work, out, a.runs)
    (out / "followup.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The experiment driver: its run plan, and its analysis end to end on synthetic per-clip CSVs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from dtwm_eval.scores import write_scores
from dtwm_eval.strata import write_strata
from experiments.synthetic_reproduction import reproduce_synthetic as rs


def test_the_run_plan_is_the_issues(tmp_path):
    s = rs.Settings(out=tmp_path / "o", work=tmp_path / "w")
    trained = s.trained()
    assert sum(v in rs.TRAINED_MANY for v, _ in trained) == 2 * 5
    assert sum(v in rs.TRAINED_ONCE for v, _ in trained) == 5 * 3
    assert trained[:7] == [(v, 1) for v in (*rs.TRAINED_MANY, *rs.TRAINED_ONCE)]  # seed by seed
    off = [e for e in s.evaluations() if e[0] == rs.PATHWAY_OFF]
    assert [e[2] for e in off] == [1, 2, 3, 4, 5] and off[0][3] == {"tactile_scale": 0}
    small = rs.Settings(out=tmp_path / "o", work=tmp_path / "w", variants=("dtwm", "control"), runs=1)
    assert [m for m, *_ in small.evaluations()] == ["dtwm", "control"]
    with pytest.raises(ValueError, match="pathway_off evaluates DTWM"):
        rs.Settings(out=tmp_path, work=tmp_path, variants=("control", "pathway_off"))
    with pytest.raises(ValueError, match="unknown variants"):
        rs.Settings(out=tmp_path, work=tmp_path, variants=("dtwm", "bogus"))


MODELS = {"dtwm": 2, "control": 2, "touchworld": 1, "vtwm": 1, "feelworld": 1, "taxel_contact": 1,
          "contact_bit": 1, "pathway_off": 2}


def _write_run(out: Path, n: int = 24) -> None:
    """A finished experiment's committed record: per-clip CSVs, strata and the manifest."""
    rng = np.random.default_rng(0)
    base = rng.normal(0.3, 0.03, n)
    touch = np.arange(n) < 8
    for model, runs in MODELS.items():
        for r in range(1, runs + 1):
            gain = 0.02 * touch if model == "dtwm" else 0.0  # DTWM ahead on touch clips only
            v = base - gain + rng.normal(0, 0.002, n)
            rows = [{"clip_id": f"ep/{i:03d}", "split": rs.EVAL_SPLIT, "model": model, "run": str(r),
                     "frame_start": 13, "frame_stop": 49, "lpips_backbone": "random",
                     "lpips_random_backbone": v[i], "lpips_w16_random_backbone": v[i],
                     "lpips_hand_random_backbone": v[i], "psnr": 20 - 3 * v[i] - (model == "dtwm"),
                     "ssim": 0.5 - v[i], "hand_iou": 1 - v[i], "hand_track_px": 30 * v[i],
                     "release_timing_agree": 1 - v[i], "sharpness_ratio": 0.5 - v[i]} for i in range(n)]
            write_scores(out / "scores" / f"{model}_run{r}.csv", rows)
    held = [{"clip_id": f"ep/{i:03d}", "split": rs.EVAL_SPLIT, "model": "held_frame", "run": "1",
             "frame_start": 13, "frame_stop": 49, "lpips_backbone": "random", "lpips_random_backbone": 0.4,
             "psnr": 18.5 + rng.normal(0, 0.01), "ssim": 0.2, "hand_iou": 0.5, "hand_track_px": 12.0}
            for i in range(n)]
    write_scores(out / "baseline" / "held_frame.csv", held)
    events = {k: False for k in ("release_chunk1", "release_chunk2", "slip_chunk1", "slip_chunk2",
                                 "contact_change", "slip_window")}
    write_strata(out / "strata.csv", {f"ep/{i:03d}": {**events, "release_chunk1": bool(touch[i]),
                                                      "stratum": "touch_relevant" if touch[i] else
                                                      "nothing_happens"} for i in range(n)})
    settings = rs.Settings(out=out, work=out, runs=2, variant_runs=1, budget_steps=600, eval_clips=24,
                           blur_check=False).to_dict()
    (out / "manifest.json").write_text(json.dumps({"settings": settings, "timings_s": {
        "synth": 10.0, "train/dtwm/run1": 100.0, "train/dtwm/run2": 120.0, "eval/step600/dtwm/run1": 50.0,
        "eval/held_frame": 40.0},
        "wall_s": 280.0}))
    (out / "SUPERSEDED.md").write_text("> **SUPERSEDED** by the rerun: test note.\n")


def test_analysis_only_rebuilds_claims_tables_and_readme_from_the_csvs(tmp_path, capsys):
    out = tmp_path / "run"
    _write_run(out)
    assert rs.main(["--out", str(out), "--work", str(tmp_path / "gone"), "--analysis-only"]) == 0
    claims = (out / "claims.md").read_text()
    assert claims.startswith("> **SUPERSEDED** by the rerun")
    assert (out / "README.md").read_text().startswith("> **SUPERSEDED** by the rerun")
    doc = json.loads((out / "claims.json").read_text())
    control = {e["key"]: e for e in doc["groups"]["DTWM beats the control"]}
    psnr = {r["subset"]: r for r in control["control_psnr"]["results"]}
    assert psnr["all clips"]["verdict"] == "agrees with the paper"  # the control's higher PSNR
    lp = {r["subset"]: r for r in control["control_lpips"]["results"]}
    assert lp["touch_relevant"]["verdict"] == "agrees with the paper" and lp["touch_relevant"]["n"] == 8
    assert lp["all clips"]["runs"] == ["1", "2"]
    assert control["control_track"]["quote"] in claims
    assert "## Power of DTWM − control" in claims and "touch-relevant clips (8 of 24" in claims
    held = claims[claims.index("## Against the held frame"):].split("touch-relevant clips:")[0]
    dtwm_row = next(line for line in held.splitlines() if line.startswith("| DTWM (ours) |"))
    control_row = next(line for line in held.splitlines() if line.startswith("| Vision-only"))
    assert dtwm_row.split(" | ")[1].endswith("*(worse)*")  # psnr: DTWM ~18.1 dB vs the held 18.5
    assert control_row.split(" | ")[1].startswith("**+0.")  # the control ~19.1 dB
    assert "Touch-relevant clips (8 clips)" in (out / "tables" / "comparison.md").read_text()
    readme = (out / "README.md").read_text()
    assert "| train dtwm | 2 | 110 | 220 |" in readme and "--runs 2 --variant-runs 1" in readme
    assert "| eval held_frame | 1 | 40 | 40 |" in readme
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["settings"]["runs"] == 2 and manifest["wall_s"] == 280.0


def test_jobs_run_together_in_order_and_stop_after_a_failure():
    import threading
    import time

    from experiments.synthetic_reproduction.stage_runner import run_jobs

    running, peak, order, lock = [0], [0], [], threading.Lock()

    def task(i, fail=False):
        def call():
            with lock:
                order.append(i)
                running[0] += 1
                peak[0] = max(peak[0], running[0])
            time.sleep(0.05)
            with lock:
                running[0] -= 1
            if fail:
                raise SystemExit(f"stage {i} failed")
        return call

    run_jobs([task(i) for i in range(4)], jobs=2)
    assert peak[0] == 2 and sorted(order) == [0, 1, 2, 3] and order[:2] in ([0, 1], [1, 0])
    order.clear()
    with pytest.raises(SystemExit, match="stage 0 failed"):
        run_jobs([task(0, fail=True), task(1), task(2), task(3)], jobs=1)
    assert order == [0]  # nothing starts after the failure
    s, _, _ = rs.parse_args(["--out", "o", "--jobs", "2", "--threads", "1"])
    assert (s.jobs, s.threads) == (2, 1)
    assert rs.readme_flags(s).endswith("--threads 1 --jobs 2")
    with pytest.raises(ValueError, match="--jobs >= 1"):
        rs.Settings(out=Path("o"), work=Path("w"), jobs=0)


class _FakeRunner:
    """Stands in for the driver's Runner: a training writes a finished checkpoint (or fails for
    the keys in ``fail``), an evaluation writes a scores.csv naming its stage; both are logged."""

    fail: set[str] = set()

    def __init__(self, *args):
        self.timings, self.order, self.scored_at = {}, [], {}

    def record(self, *args):
        pass

    def train(self, seed, args, key, note=""):
        out = Path(args[args.index("--out") + 1])
        scores = out.parents[2].parent / "o" / "scores"  # <tmp>/w/runs/<v>/run<r> -> <tmp>/o
        self.scored_at[key] = sorted(p.name for p in scores.glob("*.csv"))
        if key in self.fail:
            raise SystemExit(f"stage {key!r} failed")
        out.mkdir(parents=True, exist_ok=True)
        (out / "model.safetensors").write_bytes(b"")
        (out / "trainer_state.json").write_text(json.dumps({"step": 5}))
        self.order.append(key)

    def dtwm(self, args, key, note="", redo=False):
        out = Path(args[args.index("--out") + 1])
        out.mkdir(parents=True, exist_ok=True)
        (out / "scores.csv").write_text(f"{key}\n")
        self.order.append(key)


def _fake_experiment(tmp_path, monkeypatch, jobs: int, fail=(), runs: int = 2):
    s = rs.Settings(out=tmp_path / "o", work=tmp_path / "w", runs=runs, variant_runs=1, jobs=jobs,
                    variants=("dtwm", "control", "touchworld", "pathway_off"), budget_steps=5,
                    blur_check=False)
    runners = []
    monkeypatch.setattr(_FakeRunner, "fail", set(fail))
    monkeypatch.setattr(rs, "Runner", lambda *a: runners.append(_FakeRunner()) or runners[-1])
    monkeypatch.setattr(rs, "prepare_data", lambda s, run: s.work / "clips")
    monkeypatch.setattr(rs, "lpips_args", lambda s: [])
    monkeypatch.setattr(rs, "parse_args", lambda argv: (s, False, ()))
    monkeypatch.setattr(rs, "write_outputs", lambda *a, **k: {"groups": {}})
    s.out.mkdir(parents=True, exist_ok=True)
    (s.out / "claims.md").write_text("claims\n")
    return s, runners


MAIN1 = ["train/dtwm/run1", "train/control/run1", "eval/step5/dtwm/run1", "eval/step5/control/run1",
         "eval/step5/pathway_off/run1"]
MAIN2 = [k.replace("run1", "run2") for k in MAIN1]
HELD = ["eval/held_frame"]
OTHER1 = ["train/touchworld/run1", "eval/step5/touchworld/run1"]


def test_each_seed_is_trained_and_scored_before_the_next_starts(tmp_path, monkeypatch):
    """One job at a time: DTWM and the control first, then the other variants, seed by seed; a
    stop at any point leaves complete, paired seeds whose per-clip scores are already in
    ``--out``."""
    s, runners = _fake_experiment(tmp_path, monkeypatch, jobs=1)
    assert rs.main([]) == 0
    assert runners[0].order == MAIN1 + HELD + MAIN2 + OTHER1
    assert runners[0].scored_at["train/dtwm/run2"] == ["control_run1.csv", "dtwm_run1.csv",
                                                      "pathway_off_run1.csv"]
    assert (s.out / "scores" / "pathway_off_run2.csv").read_text() == "eval/step5/pathway_off/run2\n"
    assert (s.out / "baseline" / "held_frame.csv").read_text() == "eval/held_frame\n"


def test_two_jobs_evaluate_only_trained_checkpoints_and_a_failed_training_stops_the_run(
        tmp_path, monkeypatch):
    s, runners = _fake_experiment(tmp_path, monkeypatch, jobs=2)
    assert rs.main([]) == 0
    order = runners[0].order
    assert sorted(order) == sorted(MAIN1 + HELD + MAIN2 + OTHER1)
    for key in order:  # every evaluation after its checkpoint's training
        if key.startswith("eval/step"):  # (the held frame needs no training)
            model, r = key.split("/")[2:]
            trained = "dtwm" if model == "pathway_off" else model
            assert order.index(f"train/{trained}/{r}") < order.index(key)

    s, runners = _fake_experiment(tmp_path / "f", monkeypatch, jobs=2, fail={"train/control/run1"})
    with pytest.raises(SystemExit, match="control/run1"):
        rs.main([])
    assert "eval/step5/control/run1" not in runners[0].order  # released, raised, never run
    assert not any(k.endswith("run2") or "touchworld" in k for k in runners[0].order)


def test_a_fresh_machine_resumes_from_the_committed_scores(tmp_path, monkeypatch):
    """The work folder (corpus, checkpoints) is lost with the machine; the scores in ``--out``
    are committed. A rerun with one more seed trains and scores only that seed; scores written
    with other settings do not count."""
    import shutil

    _fake_experiment(tmp_path, monkeypatch, jobs=1)
    assert rs.main([]) == 0
    shutil.rmtree(tmp_path / "w")
    s, runners = _fake_experiment(tmp_path, monkeypatch, jobs=2, runs=3)
    assert rs.main([]) == 0
    assert sorted(runners[0].order) == ["eval/step5/control/run3", "eval/step5/dtwm/run3",
                                        "eval/step5/pathway_off/run3", "train/control/run3",
                                        "train/dtwm/run3"]
    assert len(rs.collect_scores(s)) == 3 * 3 + 1  # dtwm, control, pathway_off x 3 + touchworld

    shutil.rmtree(tmp_path / "w")
    s, runners = _fake_experiment(tmp_path, monkeypatch, jobs=1, runs=1)
    s.eval_clips = 12  # another held-out set: nothing recorded counts
    assert rs.main([]) == 0
    assert runners[0].order == MAIN1 + HELD + OTHER1

    split = s.work / "clips" / "splits" / f"{rs.EVAL_SPLIT}.txt"  # a corpus that gave other clips
    split.parent.mkdir(parents=True)
    split.write_text("ep/000\n")
    assert rs.recorded(s) == {}

"""Power calculation: variance components recovered from simulated pilots, the formula's N."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dtwm_eval import power, stats
from dtwm_eval.commands.power import main as power_main
from dtwm_eval.scores import ScoreTable, write_scores


def _pilot(n=300, seeds=6, sd_clip=0.3, sd_seed=0.2, sd_resid=0.5, delta=-0.1, rng_seed=0):
    """Rows of dtwm and control with d[c, s] = delta + b[s] + u[c] + e[c, s]."""
    rng = np.random.default_rng(rng_seed)
    u, b = rng.normal(0, sd_clip, n), rng.normal(0, sd_seed, seeds)
    rows = []
    for s in range(seeds):
        base = 10 + rng.normal(0, 1.0, n)  # control scores; any clip level cancels in d
        d = delta + b[s] + u + rng.normal(0, sd_resid, n)
        for i in range(n):
            for model, v in (("control", base[i]), ("dtwm", base[i] + d[i])):
                rows.append({"clip_id": f"c{i}", "split": "s", "model": model, "run": str(s + 1),
                             "hand_track_px": v})
    return ScoreTable(rows)


def test_components_are_recovered():
    p = power.estimate(_pilot(), "hand_track_px")
    assert (p.clips, p.seeds) == (300, 6)
    assert p.var_clip == pytest.approx(0.09, rel=0.25)
    assert p.var_resid == pytest.approx(0.25, rel=0.1)
    assert p.baseline_mean == pytest.approx(10, abs=0.1)


def test_predicted_half_width_matches_the_protocol_interval():
    table = _pilot(n=200, seeds=4, sd_seed=0.0)
    p = power.estimate(table, "hand_track_px")
    _, va, vb = stats.paired(table.per_clip("hand_track_px", "dtwm"), table.per_clip("hand_track_px", "control"))
    ci = stats.mean_difference_ci(va - vb)
    assert p.half_width(200, 4) == pytest.approx((ci.high - ci.low) / 2, rel=0.15)


def test_clips_needed_is_the_formula():
    p = power.Pilot("m", 0.0, 1.0, 30, 3, var_clip=0.04, var_seed=0.01, var_resid=0.09)
    z = 1.959963984540054
    assert p.clips_needed(0.05, seeds=3) == math.ceil(z * z * (0.04 + 0.03) / 0.0025)
    assert p.clips_needed(0.05, seeds=3, power=0.8) == math.ceil((z + 0.8416212335729143) ** 2 * 0.07 / 0.0025)
    assert p.half_width(p.clips_needed(0.05, 3), 3) <= 0.05
    assert p.seeds_needed(0.05) == math.ceil(z * z * 0.01 / 0.0025)
    with pytest.raises(ValueError, match="non-zero"):
        p.clips_needed(0.0, 3)


def test_a_relative_effect_of_a_zero_control_mean_is_reported_not_raised():
    """A control whose mean error is 0 (a small stratum, a short smoke run) has no relative effect."""
    p = power.Pilot("release_onset_err", 0.0, 0.0, 4, 2, var_clip=0.0, var_seed=0.0, var_resid=0.0)
    lines = power.report(p, (0.05, 0.25), seeds=5, relative=True)
    assert len(lines) == 3 and all("n/a" in line for line in lines[1:])


def test_command_on_score_files(tmp_path, capsys):
    path = tmp_path / "pilot.csv"
    write_scores(path, [{**r, "frame_start": 13, "frame_stop": 49, "lpips_backbone": "none"}
                        for r in _pilot(n=20, seeds=3).rows])
    assert power_main(["--scores", str(path), "--effect-rel", "0.05", "--metrics", "hand_track_px",
                       "hand_iou"]) == 0
    out = capsys.readouterr().out
    assert "`hand_track_px`: pilot of 20 clips x 3 seeds" in out
    assert "`hand_iou`: skipped (no column 'hand_iou' in the scores)" in out


def test_dtwm_power_is_registered_in_the_cli(tmp_path, capsys):
    from dtwm_ros.cli import main

    path = tmp_path / "pilot.csv"
    write_scores(path, [{**r, "frame_start": 13, "frame_stop": 49, "lpips_backbone": "none"}
                        for r in _pilot(n=20, seeds=3).rows])
    assert main(["power", "--scores", str(path), "--effect", "0.1", "--metrics",
                 "hand_track_px"]) == 0
    assert "`hand_track_px`: pilot of 20 clips x 3 seeds" in capsys.readouterr().out

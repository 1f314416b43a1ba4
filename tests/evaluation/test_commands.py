"""``dtwm score`` and ``dtwm tables`` end to end on small synthetic clips on disk.

LPIPS runs with a random AlexNet trunk (``--random-lpips-backbone``): the columns are named
``lpips_random_backbone`` and the tables label them so.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from dtwm_eval.io import save_ground_truth, save_prediction
from dtwm_eval.scores import ScoreTable
from dtwm_eval.synthetic import synthetic_pair
from dtwm_ros.cli import main

HW = (64, 96)


@pytest.fixture(scope="module")
def clips_on_disk(tmp_path_factory):
    root = tmp_path_factory.mktemp("clips")
    ids = []
    for seed in range(2):
        gt, pred = synthetic_pair(seed, hw=HW)
        save_ground_truth(root / "gt", gt.clip_id, gt.frames, skeleton=gt.skeleton)
        save_prediction(root / "dtwm", gt.clip_id, np.stack([np.kron(f, np.ones((2, 2, 1), np.uint8))
                                                             for f in pred[13:]]))  # 2x: resized back
        save_prediction(root / "vision_only", gt.clip_id, pred, first_frame=0)
        ids.append(gt.clip_id)
    (root / "cfg.json").write_text(json.dumps({"score_hw": list(HW), "hand": {"crop_size": 24},
                                               "hand_crop_size": 64}))
    return root, ids


def _score(root, model, out, *extra):
    return main(["score", "--pred", str(root / model), "--gt", str(root / "gt"), "--out", str(out),
                 "--model", model, "--score-config", str(root / "cfg.json"), "--random-lpips-backbone",
                 "--threads", "1", *extra])


def test_score_resume_and_tables(clips_on_disk, tmp_path, capsys):
    root, ids = clips_on_disk
    out = tmp_path / "scores.csv"
    assert _score(root, "dtwm", out, "--sanity") == 0
    assert _score(root, "vision_only", out, "--sanity", "--limit", "1") == 0
    assert _score(root, "vision_only", out, "--sanity") == 0  # resumes: scores the second clip only
    assert "1 clip(s) already in" in capsys.readouterr().out
    table = ScoreTable.read([out])
    assert len(table) == 4 and table.models() == ["dtwm", "vision_only"]
    assert {r["lpips_backbone"] for r in table.rows} == {"random"}
    assert table.has("lpips_random_backbone") and not table.has("lpips")
    cfg = json.loads(out.with_suffix(".config.json").read_text())
    assert cfg["lpips_backbone"] == "random" and cfg["score_config"]["blur_sigmas"] == [1.0, 2.0, 3.0]

    tables_dir = tmp_path / "tables"
    assert main(["tables", "--scores", str(out), "--out", str(tables_dir)]) == 0
    assert (tables_dir / "sanity.md").is_file() and (tables_dir / "comparison.tex").is_file()
    md = (tables_dir / "comparison.md").read_text()
    assert "(random backbone)" in md and "all (2 clips)" in md


def test_a_bad_clip_is_skipped_and_reported(clips_on_disk, tmp_path, capsys):
    root, ids = clips_on_disk
    pred = tmp_path / "broken"
    for cid in ids:
        save_prediction(pred, cid, np.zeros((36, *HW, 3), np.uint8))
    (pred / f"{ids[0]}.npz").write_bytes(b"not a zip file")
    out = tmp_path / "s.csv"
    rc = main(["score", "--pred", str(pred), "--gt", str(root / "gt"), "--out", str(out), "--no-lpips",
               "--score-config", str(root / "cfg.json")])
    assert rc == 1
    text = capsys.readouterr().out
    assert "1 clip(s) skipped" in text and ids[0] in text
    assert [r["clip_id"] for r in ScoreTable.read([out]).rows] == [ids[1]]


def test_missing_alexnet_weights_stop_with_the_file_name(clips_on_disk, tmp_path, monkeypatch):
    root, _ = clips_on_disk
    monkeypatch.setenv("TORCH_HOME", str(tmp_path / "th"))
    with pytest.raises(SystemExit, match="alexnet-owt-7be5be79.pth"):
        main(["score", "--pred", str(root / "dtwm"), "--gt", str(root / "gt"), "--out", str(tmp_path / "x.csv")])
    assert not (tmp_path / "x.csv").exists()

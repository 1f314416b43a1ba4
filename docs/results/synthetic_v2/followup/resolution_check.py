# Does predicting at the scored resolution (the anchored composition at 320x432) rescue the
# trained runs against the held frame? DTWM run 1 of this experiment, first N held-out clips.
#   .venv/bin/python docs/results/synthetic_v2/followup/resolution_check.py 8   (~4 min, 1 thread)
import json, sys, numpy as np, torch
torch.set_num_threads(1)
from pathlib import Path
from dtwm_model.predictor import Predictor
from dtwm_eval.io import ClipCacheGroundTruth, ground_truth_from_sample
from dtwm_eval.scoring import ClipScorer
from dtwm_eval.config import ScoreConfig
from dtwm_eval.evaluate import clip_seed
from dtwm_eval.io import PredictedClip
from dtwm_data.clip_window import window_from_clip
from dtwm_data import keys
clips = Path('/work/runs/synthetic_v2_work/clips')
src = ClipCacheGroundTruth(clips)
ids = src.clip_ids('session_heldout')[:int(sys.argv[1])]
pred = Predictor.from_checkpoint(Path('/work/runs/synthetic_v2_work/runs/dtwm/run1'), 'cpu')
sc = ClipScorer(ScoreConfig(), None)
res = {'model': [], 'score_hw': [], 'held': []}
for cid in ids:
    s = src.sample(cid); gt = ground_truth_from_sample(s, src.camera)
    w = window_from_clip(s)
    for name, hw in (('model', None), ('score_hw', tuple(sc.config.score_hw))):
        g = torch.Generator().manual_seed(clip_seed(0, cid))
        p = pred.predict(w, generator=g, out_hw=hw) if hw else pred.predict(w, generator=g)
        res[name].append(sc.score(PredictedClip(cid, p.frames, keys.OBSERVE_FRAMES), gt))
    held = np.repeat(np.asarray(s.video[12:13]), 36, axis=0)
    res['held'].append(sc.score(PredictedClip(cid, held, keys.OBSERVE_FRAMES), gt))
for m in ('psnr','ssim','hand_iou','hand_track_px'):
    print(m, {k: round(float(np.nanmean([r[m] for r in v])),3) for k, v in res.items()})

# --- 2026-12-12T17:23:13: 1500 steps, 3 runs
# synthetic corpus
OMP_NUM_THREADS=2 dtwm synth --out benchmarks/out/synthetic/corpus --episodes 60 --seed 0 --frames-per-episode 150:400 --overwrite
# 49-frame clips
OMP_NUM_THREADS=2 dtwm clips --corpus benchmarks/out/synthetic/corpus --out benchmarks/out/synthetic/clips --overwrite --no-progress
# splits; the held-out split is subsampled to 30 clips
OMP_NUM_THREADS=2 dtwm splits --clips benchmarks/out/synthetic/clips --seed 0 --session-heldout-max-clips 30
# channel statistics (train reads <clips>/channel_stats.json) and contact table
OMP_NUM_THREADS=2 dtwm stats --clips benchmarks/out/synthetic/clips --out benchmarks/out/synthetic/clips --no-progress
# dtwm run 1: seed 0
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/synthetic/configs/tiny-dtwm.json --clips benchmarks/out/synthetic/clips --out benchmarks/out/synthetic/runs/dtwm/run1 --steps 1500 --no-progress --batch-size 2 --seed 0
# --- 2026-12-12T17:27:55: 3000 steps, 3 runs
# dtwm run 1: seed 0
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/synthetic/configs/tiny-dtwm.json --clips benchmarks/out/synthetic/clips --out benchmarks/out/synthetic/runs/dtwm/run1 --steps 3000 --no-progress --batch-size 2 --seed 0
# --- 2026-12-12T17:35:39: 2000 steps, 3 runs
# dtwm run 1: seed 0 (resumed from step 2000)
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --resume benchmarks/out/synthetic/runs/dtwm/run1/checkpoints/step-002000 --clips benchmarks/out/synthetic/clips --out benchmarks/out/synthetic/runs/dtwm/run1 --steps 2000 --no-progress
# control run 1: seed 0
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/synthetic/configs/tiny-control.json --clips benchmarks/out/synthetic/clips --out benchmarks/out/synthetic/runs/control/run1 --steps 2000 --no-progress --batch-size 2 --seed 0
# dtwm run 2: seed 1
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 1 -- train --config benchmarks/out/synthetic/configs/tiny-dtwm.json --clips benchmarks/out/synthetic/clips --out benchmarks/out/synthetic/runs/dtwm/run2 --steps 2000 --no-progress --batch-size 2 --seed 1
# control run 2: seed 1
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 1 -- train --config benchmarks/out/synthetic/configs/tiny-control.json --clips benchmarks/out/synthetic/clips --out benchmarks/out/synthetic/runs/control/run2 --steps 2000 --no-progress --batch-size 2 --seed 1
# dtwm run 3: seed 2
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 2 -- train --config benchmarks/out/synthetic/configs/tiny-dtwm.json --clips benchmarks/out/synthetic/clips --out benchmarks/out/synthetic/runs/dtwm/run3 --steps 2000 --no-progress --batch-size 2 --seed 2
# control run 3: seed 2
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 2 -- train --config benchmarks/out/synthetic/configs/tiny-control.json --clips benchmarks/out/synthetic/clips --out benchmarks/out/synthetic/runs/control/run3 --steps 2000 --no-progress --batch-size 2 --seed 2
# touchworld run 1: seed 0
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/synthetic/configs/tiny-touchworld.json --clips benchmarks/out/synthetic/clips --out benchmarks/out/synthetic/runs/touchworld/run1 --steps 2000 --no-progress --batch-size 2 --seed 0
# vtwm run 1: seed 0
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/synthetic/configs/tiny-vtwm.json --clips benchmarks/out/synthetic/clips --out benchmarks/out/synthetic/runs/vtwm/run1 --steps 2000 --no-progress --batch-size 2 --seed 0
# feelworld run 1: seed 0
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/synthetic/configs/tiny-feelworld.json --clips benchmarks/out/synthetic/clips --out benchmarks/out/synthetic/runs/feelworld/run1 --steps 2000 --no-progress --batch-size 2 --seed 0
# taxel_contact run 1: seed 0
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/synthetic/configs/tiny-taxel_contact.json --clips benchmarks/out/synthetic/clips --out benchmarks/out/synthetic/runs/taxel_contact/run1 --steps 2000 --no-progress --batch-size 2 --seed 0
# contact_bit run 1: seed 0
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/synthetic/configs/tiny-contact_bit.json --clips benchmarks/out/synthetic/clips --out benchmarks/out/synthetic/runs/contact_bit/run1 --steps 2000 --no-progress --batch-size 2 --seed 0
# dtwm run 1
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic/runs/dtwm/run1 --clips benchmarks/out/synthetic/clips --split session_heldout --out benchmarks/out/synthetic/eval/step2000/dtwm/run1 --model dtwm --run 1 --seed 0 --threads 2 --set guidance_scale=1.0 --random-lpips-backbone
# control run 1
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic/runs/control/run1 --clips benchmarks/out/synthetic/clips --split session_heldout --out benchmarks/out/synthetic/eval/step2000/control/run1 --model control --run 1 --seed 0 --threads 2 --set guidance_scale=1.0 --random-lpips-backbone
# dtwm run 2
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic/runs/dtwm/run2 --clips benchmarks/out/synthetic/clips --split session_heldout --out benchmarks/out/synthetic/eval/step2000/dtwm/run2 --model dtwm --run 2 --seed 0 --threads 2 --set guidance_scale=1.0 --random-lpips-backbone
# control run 2
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic/runs/control/run2 --clips benchmarks/out/synthetic/clips --split session_heldout --out benchmarks/out/synthetic/eval/step2000/control/run2 --model control --run 2 --seed 0 --threads 2 --set guidance_scale=1.0 --random-lpips-backbone
# dtwm run 3
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic/runs/dtwm/run3 --clips benchmarks/out/synthetic/clips --split session_heldout --out benchmarks/out/synthetic/eval/step2000/dtwm/run3 --model dtwm --run 3 --seed 0 --threads 2 --set guidance_scale=1.0 --random-lpips-backbone
# control run 3
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic/runs/control/run3 --clips benchmarks/out/synthetic/clips --split session_heldout --out benchmarks/out/synthetic/eval/step2000/control/run3 --model control --run 3 --seed 0 --threads 2 --set guidance_scale=1.0 --random-lpips-backbone
# touchworld run 1
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic/runs/touchworld/run1 --clips benchmarks/out/synthetic/clips --split session_heldout --out benchmarks/out/synthetic/eval/step2000/touchworld/run1 --model touchworld --run 1 --seed 0 --threads 2 --set guidance_scale=1.0 --random-lpips-backbone
# vtwm run 1
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic/runs/vtwm/run1 --clips benchmarks/out/synthetic/clips --split session_heldout --out benchmarks/out/synthetic/eval/step2000/vtwm/run1 --model vtwm --run 1 --seed 0 --threads 2 --set guidance_scale=1.0 --random-lpips-backbone
# feelworld run 1
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic/runs/feelworld/run1 --clips benchmarks/out/synthetic/clips --split session_heldout --out benchmarks/out/synthetic/eval/step2000/feelworld/run1 --model feelworld --run 1 --seed 0 --threads 2 --set guidance_scale=1.0 --random-lpips-backbone
# taxel_contact run 1
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic/runs/taxel_contact/run1 --clips benchmarks/out/synthetic/clips --split session_heldout --out benchmarks/out/synthetic/eval/step2000/taxel_contact/run1 --model taxel_contact --run 1 --seed 0 --threads 2 --set guidance_scale=1.0 --random-lpips-backbone
# contact_bit run 1
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic/runs/contact_bit/run1 --clips benchmarks/out/synthetic/clips --split session_heldout --out benchmarks/out/synthetic/eval/step2000/contact_bit/run1 --model contact_bit --run 1 --seed 0 --threads 2 --set guidance_scale=1.0 --random-lpips-backbone
# pathway_off run 1
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic/runs/dtwm/run1 --clips benchmarks/out/synthetic/clips --split session_heldout --out benchmarks/out/synthetic/eval/step2000/pathway_off/run1 --model pathway_off --run 1 --seed 0 --threads 2 --set guidance_scale=1.0 --set tactile_scale=0 --random-lpips-backbone
# pathway_off run 2
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic/runs/dtwm/run2 --clips benchmarks/out/synthetic/clips --split session_heldout --out benchmarks/out/synthetic/eval/step2000/pathway_off/run2 --model pathway_off --run 2 --seed 0 --threads 2 --set guidance_scale=1.0 --set tactile_scale=0 --random-lpips-backbone
# pathway_off run 3
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic/runs/dtwm/run3 --clips benchmarks/out/synthetic/clips --split session_heldout --out benchmarks/out/synthetic/eval/step2000/pathway_off/run3 --model pathway_off --run 3 --seed 0 --threads 2 --set guidance_scale=1.0 --set tactile_scale=0 --random-lpips-backbone
# the paper's table layouts
OMP_NUM_THREADS=2 dtwm tables --scores docs/results/synthetic/scores/dtwm_run1.csv docs/results/synthetic/scores/control_run1.csv docs/results/synthetic/scores/dtwm_run2.csv docs/results/synthetic/scores/control_run2.csv docs/results/synthetic/scores/dtwm_run3.csv docs/results/synthetic/scores/control_run3.csv docs/results/synthetic/scores/touchworld_run1.csv docs/results/synthetic/scores/vtwm_run1.csv docs/results/synthetic/scores/feelworld_run1.csv docs/results/synthetic/scores/taxel_contact_run1.csv docs/results/synthetic/scores/contact_bit_run1.csv docs/results/synthetic/scores/pathway_off_run1.csv docs/results/synthetic/scores/pathway_off_run2.csv docs/results/synthetic/scores/pathway_off_run3.csv --out docs/results/synthetic/tables --spec docs/results/synthetic/table_spec.json
# --- 2026-12-12T19:19:16: --analysis-only (scores, tables and claims rebuilt from the finished evaluations)
# the paper's table layouts
OMP_NUM_THREADS=2 dtwm tables --scores docs/results/synthetic/scores/dtwm_run1.csv docs/results/synthetic/scores/control_run1.csv docs/results/synthetic/scores/dtwm_run2.csv docs/results/synthetic/scores/control_run2.csv docs/results/synthetic/scores/dtwm_run3.csv docs/results/synthetic/scores/control_run3.csv docs/results/synthetic/scores/touchworld_run1.csv docs/results/synthetic/scores/vtwm_run1.csv docs/results/synthetic/scores/feelworld_run1.csv docs/results/synthetic/scores/taxel_contact_run1.csv docs/results/synthetic/scores/contact_bit_run1.csv docs/results/synthetic/scores/pathway_off_run1.csv docs/results/synthetic/scores/pathway_off_run2.csv docs/results/synthetic/scores/pathway_off_run3.csv --out docs/results/synthetic/tables --spec docs/results/synthetic/table_spec.json
# --- 2026-12-12T19:33:07: --analysis-only (scores, tables and claims rebuilt from the finished evaluations)
# the paper's table layouts
OMP_NUM_THREADS=2 dtwm tables --scores docs/results/synthetic/scores/dtwm_run1.csv docs/results/synthetic/scores/control_run1.csv docs/results/synthetic/scores/dtwm_run2.csv docs/results/synthetic/scores/control_run2.csv docs/results/synthetic/scores/dtwm_run3.csv docs/results/synthetic/scores/control_run3.csv docs/results/synthetic/scores/touchworld_run1.csv docs/results/synthetic/scores/vtwm_run1.csv docs/results/synthetic/scores/feelworld_run1.csv docs/results/synthetic/scores/taxel_contact_run1.csv docs/results/synthetic/scores/contact_bit_run1.csv docs/results/synthetic/scores/pathway_off_run1.csv docs/results/synthetic/scores/pathway_off_run2.csv docs/results/synthetic/scores/pathway_off_run3.csv --out docs/results/synthetic/tables --spec docs/results/synthetic/table_spec.json
# the same layouts on run 1 of every model (one seed: variants trained once compare fairly)
OMP_NUM_THREADS=2 dtwm tables --scores docs/results/synthetic/scores/dtwm_run1.csv docs/results/synthetic/scores/control_run1.csv docs/results/synthetic/scores/touchworld_run1.csv docs/results/synthetic/scores/vtwm_run1.csv docs/results/synthetic/scores/feelworld_run1.csv docs/results/synthetic/scores/taxel_contact_run1.csv docs/results/synthetic/scores/contact_bit_run1.csv docs/results/synthetic/scores/pathway_off_run1.csv --out docs/results/synthetic/tables_run1 --spec docs/results/synthetic/table_spec.json
# --- 2026-12-15: strata.csv for the re-analysis (issue #11). The work folder was gone, so the corpus was
# regenerated from its seed and only the 8 held-out episodes were cut into clips (their ids and the first
# analysis's stratum counts, 21 contact changes / 9 none / 8 releases, came out identical):
OMP_NUM_THREADS=1 dtwm synth --out /tmp/analysis_old/corpus --episodes 60 --seed 0 --frames-per-episode 150:400 --overwrite
# (a corpus folder linking the 8 episodes of scores/*.csv, /tmp/analysis_old/sub)
OMP_NUM_THREADS=1 dtwm clips --corpus /tmp/analysis_old/sub --out /tmp/analysis_old/clips --overwrite --no-progress
python -c "from dtwm_eval.strata import clip_cache_strata, write_strata; import csv; ids = [r['clip_id'] for r in csv.DictReader(open('docs/results/synthetic/scores/dtwm_run1.csv'))]; write_strata('docs/results/synthetic/strata.csv', clip_cache_strata('/tmp/analysis_old/clips', ids))"
# --- 2026-12-15T04:32:11: --analysis-only (strata, tables and claims rebuilt from the per-clip scores)
# the paper's table layouts, all clips and per stratum
OMP_NUM_THREADS=2 dtwm tables --scores docs/results/synthetic/scores/dtwm_run1.csv docs/results/synthetic/scores/control_run1.csv docs/results/synthetic/scores/touchworld_run1.csv docs/results/synthetic/scores/vtwm_run1.csv docs/results/synthetic/scores/feelworld_run1.csv docs/results/synthetic/scores/taxel_contact_run1.csv docs/results/synthetic/scores/contact_bit_run1.csv docs/results/synthetic/scores/dtwm_run2.csv docs/results/synthetic/scores/control_run2.csv docs/results/synthetic/scores/dtwm_run3.csv docs/results/synthetic/scores/control_run3.csv docs/results/synthetic/scores/pathway_off_run1.csv docs/results/synthetic/scores/pathway_off_run2.csv docs/results/synthetic/scores/pathway_off_run3.csv --out docs/results/synthetic/tables --spec docs/results/synthetic/table_spec.json --split-list touch_relevant=docs/results/synthetic/strata/touch_relevant.txt --split-list nothing_happens=docs/results/synthetic/strata/nothing_happens.txt
# the same layouts on run 1 of every model (one seed: variants trained once compare fairly)
OMP_NUM_THREADS=2 dtwm tables --scores docs/results/synthetic/scores/dtwm_run1.csv docs/results/synthetic/scores/control_run1.csv docs/results/synthetic/scores/touchworld_run1.csv docs/results/synthetic/scores/vtwm_run1.csv docs/results/synthetic/scores/feelworld_run1.csv docs/results/synthetic/scores/taxel_contact_run1.csv docs/results/synthetic/scores/contact_bit_run1.csv docs/results/synthetic/scores/pathway_off_run1.csv --out docs/results/synthetic/tables_run1 --spec docs/results/synthetic/table_spec.json --split-list touch_relevant=docs/results/synthetic/strata/touch_relevant.txt --split-list nothing_happens=docs/results/synthetic/strata/nothing_happens.txt
# --- 2026-12-15T04:53:15: --analysis-only (strata, tables and claims rebuilt from the per-clip scores)
# the paper's table layouts, all clips and per stratum
OMP_NUM_THREADS=2 dtwm tables --scores docs/results/synthetic/scores/dtwm_run1.csv docs/results/synthetic/scores/control_run1.csv docs/results/synthetic/scores/touchworld_run1.csv docs/results/synthetic/scores/vtwm_run1.csv docs/results/synthetic/scores/feelworld_run1.csv docs/results/synthetic/scores/taxel_contact_run1.csv docs/results/synthetic/scores/contact_bit_run1.csv docs/results/synthetic/scores/dtwm_run2.csv docs/results/synthetic/scores/control_run2.csv docs/results/synthetic/scores/dtwm_run3.csv docs/results/synthetic/scores/control_run3.csv docs/results/synthetic/scores/pathway_off_run1.csv docs/results/synthetic/scores/pathway_off_run2.csv docs/results/synthetic/scores/pathway_off_run3.csv --out docs/results/synthetic/tables --spec docs/results/synthetic/table_spec.json --split-list touch_relevant=docs/results/synthetic/strata/touch_relevant.txt --split-list nothing_happens=docs/results/synthetic/strata/nothing_happens.txt
# the same layouts on run 1 of every model (one seed: variants trained once compare fairly)
OMP_NUM_THREADS=2 dtwm tables --scores docs/results/synthetic/scores/dtwm_run1.csv docs/results/synthetic/scores/control_run1.csv docs/results/synthetic/scores/touchworld_run1.csv docs/results/synthetic/scores/vtwm_run1.csv docs/results/synthetic/scores/feelworld_run1.csv docs/results/synthetic/scores/taxel_contact_run1.csv docs/results/synthetic/scores/contact_bit_run1.csv docs/results/synthetic/scores/pathway_off_run1.csv --out docs/results/synthetic/tables_run1 --spec docs/results/synthetic/table_spec.json --split-list touch_relevant=docs/results/synthetic/strata/touch_relevant.txt --split-list nothing_happens=docs/results/synthetic/strata/nothing_happens.txt

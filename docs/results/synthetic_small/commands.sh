# --- 2026-12-12T16:29:41: 600 steps, 2 runs
# synthetic corpus
OMP_NUM_THREADS=2 dtwm synth --out benchmarks/out/synthetic_small/corpus --episodes 40 --seed 0 --frames-per-episode 150:400 --overwrite
# 49-frame clips
OMP_NUM_THREADS=2 dtwm clips --corpus benchmarks/out/synthetic_small/corpus --out benchmarks/out/synthetic_small/clips --overwrite --no-progress
# splits; the held-out split is subsampled to 12 clips
OMP_NUM_THREADS=2 dtwm splits --clips benchmarks/out/synthetic_small/clips --seed 0 --session-heldout-max-clips 12
# channel statistics (train reads <clips>/channel_stats.json) and contact table
OMP_NUM_THREADS=2 dtwm stats --clips benchmarks/out/synthetic_small/clips --out benchmarks/out/synthetic_small/clips --no-progress
# dtwm run 1: seed 0
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/synthetic_small/configs/tiny-dtwm.json --clips benchmarks/out/synthetic_small/clips --out benchmarks/out/synthetic_small/runs/dtwm/run1 --steps 600 --no-progress --batch-size 2 --seed 0
# control run 1: seed 0
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/synthetic_small/configs/tiny-control.json --clips benchmarks/out/synthetic_small/clips --out benchmarks/out/synthetic_small/runs/control/run1 --steps 600 --no-progress --batch-size 2 --seed 0
# dtwm run 2: seed 1
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 1 -- train --config benchmarks/out/synthetic_small/configs/tiny-dtwm.json --clips benchmarks/out/synthetic_small/clips --out benchmarks/out/synthetic_small/runs/dtwm/run2 --steps 600 --no-progress --batch-size 2 --seed 1
# control run 2: seed 1
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 1 -- train --config benchmarks/out/synthetic_small/configs/tiny-control.json --clips benchmarks/out/synthetic_small/clips --out benchmarks/out/synthetic_small/runs/control/run2 --steps 600 --no-progress --batch-size 2 --seed 1
# touchworld run 1: seed 0
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/synthetic_small/configs/tiny-touchworld.json --clips benchmarks/out/synthetic_small/clips --out benchmarks/out/synthetic_small/runs/touchworld/run1 --steps 600 --no-progress --batch-size 2 --seed 0
# vtwm run 1: seed 0
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/synthetic_small/configs/tiny-vtwm.json --clips benchmarks/out/synthetic_small/clips --out benchmarks/out/synthetic_small/runs/vtwm/run1 --steps 600 --no-progress --batch-size 2 --seed 0
# feelworld run 1: seed 0
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/synthetic_small/configs/tiny-feelworld.json --clips benchmarks/out/synthetic_small/clips --out benchmarks/out/synthetic_small/runs/feelworld/run1 --steps 600 --no-progress --batch-size 2 --seed 0
# taxel_contact run 1: seed 0
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/synthetic_small/configs/tiny-taxel_contact.json --clips benchmarks/out/synthetic_small/clips --out benchmarks/out/synthetic_small/runs/taxel_contact/run1 --steps 600 --no-progress --batch-size 2 --seed 0
# contact_bit run 1: seed 0
OMP_NUM_THREADS=2 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/synthetic_small/configs/tiny-contact_bit.json --clips benchmarks/out/synthetic_small/clips --out benchmarks/out/synthetic_small/runs/contact_bit/run1 --steps 600 --no-progress --batch-size 2 --seed 0
# dtwm run 1
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic_small/runs/dtwm/run1 --clips benchmarks/out/synthetic_small/clips --split session_heldout --out benchmarks/out/synthetic_small/eval/step600/dtwm/run1 --model dtwm --run 1 --seed 0 --threads 2 --set guidance_scale=1.0 --random-lpips-backbone
# control run 1
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic_small/runs/control/run1 --clips benchmarks/out/synthetic_small/clips --split session_heldout --out benchmarks/out/synthetic_small/eval/step600/control/run1 --model control --run 1 --seed 0 --threads 2 --set guidance_scale=1.0 --random-lpips-backbone
# dtwm run 2
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic_small/runs/dtwm/run2 --clips benchmarks/out/synthetic_small/clips --split session_heldout --out benchmarks/out/synthetic_small/eval/step600/dtwm/run2 --model dtwm --run 2 --seed 0 --threads 2 --set guidance_scale=1.0 --random-lpips-backbone
# control run 2
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic_small/runs/control/run2 --clips benchmarks/out/synthetic_small/clips --split session_heldout --out benchmarks/out/synthetic_small/eval/step600/control/run2 --model control --run 2 --seed 0 --threads 2 --set guidance_scale=1.0 --random-lpips-backbone
# touchworld run 1
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic_small/runs/touchworld/run1 --clips benchmarks/out/synthetic_small/clips --split session_heldout --out benchmarks/out/synthetic_small/eval/step600/touchworld/run1 --model touchworld --run 1 --seed 0 --threads 2 --set guidance_scale=1.0 --random-lpips-backbone
# vtwm run 1
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic_small/runs/vtwm/run1 --clips benchmarks/out/synthetic_small/clips --split session_heldout --out benchmarks/out/synthetic_small/eval/step600/vtwm/run1 --model vtwm --run 1 --seed 0 --threads 2 --set guidance_scale=1.0 --random-lpips-backbone
# feelworld run 1
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic_small/runs/feelworld/run1 --clips benchmarks/out/synthetic_small/clips --split session_heldout --out benchmarks/out/synthetic_small/eval/step600/feelworld/run1 --model feelworld --run 1 --seed 0 --threads 2 --set guidance_scale=1.0 --random-lpips-backbone
# taxel_contact run 1
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic_small/runs/taxel_contact/run1 --clips benchmarks/out/synthetic_small/clips --split session_heldout --out benchmarks/out/synthetic_small/eval/step600/taxel_contact/run1 --model taxel_contact --run 1 --seed 0 --threads 2 --set guidance_scale=1.0 --random-lpips-backbone
# contact_bit run 1
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic_small/runs/contact_bit/run1 --clips benchmarks/out/synthetic_small/clips --split session_heldout --out benchmarks/out/synthetic_small/eval/step600/contact_bit/run1 --model contact_bit --run 1 --seed 0 --threads 2 --set guidance_scale=1.0 --random-lpips-backbone
# pathway_off run 1
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic_small/runs/dtwm/run1 --clips benchmarks/out/synthetic_small/clips --split session_heldout --out benchmarks/out/synthetic_small/eval/step600/pathway_off/run1 --model pathway_off --run 1 --seed 0 --threads 2 --set guidance_scale=1.0 --set tactile_scale=0 --random-lpips-backbone
# pathway_off run 2
OMP_NUM_THREADS=2 dtwm eval --checkpoint benchmarks/out/synthetic_small/runs/dtwm/run2 --clips benchmarks/out/synthetic_small/clips --split session_heldout --out benchmarks/out/synthetic_small/eval/step600/pathway_off/run2 --model pathway_off --run 2 --seed 0 --threads 2 --set guidance_scale=1.0 --set tactile_scale=0 --random-lpips-backbone
# the paper's table layouts
OMP_NUM_THREADS=2 dtwm tables --scores docs/results/synthetic_small/scores/dtwm_run1.csv docs/results/synthetic_small/scores/control_run1.csv docs/results/synthetic_small/scores/dtwm_run2.csv docs/results/synthetic_small/scores/control_run2.csv docs/results/synthetic_small/scores/touchworld_run1.csv docs/results/synthetic_small/scores/vtwm_run1.csv docs/results/synthetic_small/scores/feelworld_run1.csv docs/results/synthetic_small/scores/taxel_contact_run1.csv docs/results/synthetic_small/scores/contact_bit_run1.csv docs/results/synthetic_small/scores/pathway_off_run1.csv docs/results/synthetic_small/scores/pathway_off_run2.csv --out docs/results/synthetic_small/tables --spec docs/results/synthetic_small/table_spec.json
# --- 2026-12-12T17:35:03: --analysis-only (scores, tables and claims rebuilt from the finished evaluations)
# the paper's table layouts
OMP_NUM_THREADS=2 dtwm tables --scores docs/results/synthetic_small/scores/dtwm_run1.csv docs/results/synthetic_small/scores/control_run1.csv docs/results/synthetic_small/scores/dtwm_run2.csv docs/results/synthetic_small/scores/control_run2.csv docs/results/synthetic_small/scores/touchworld_run1.csv docs/results/synthetic_small/scores/vtwm_run1.csv docs/results/synthetic_small/scores/feelworld_run1.csv docs/results/synthetic_small/scores/taxel_contact_run1.csv docs/results/synthetic_small/scores/contact_bit_run1.csv docs/results/synthetic_small/scores/pathway_off_run1.csv docs/results/synthetic_small/scores/pathway_off_run2.csv --out docs/results/synthetic_small/tables --spec docs/results/synthetic_small/table_spec.json

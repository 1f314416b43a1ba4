# --- 2026-12-12T15:19:05: 20 steps, 1 runs
# synthetic corpus
OMP_NUM_THREADS=1 dtwm synth --out benchmarks/out/smoke/corpus --episodes 10 --seed 0 --frames-per-episode 150:400 --overwrite
# 49-frame clips
OMP_NUM_THREADS=1 dtwm clips --corpus benchmarks/out/smoke/corpus --out benchmarks/out/smoke/clips --overwrite --no-progress
# splits; the held-out split is subsampled to 4 clips
OMP_NUM_THREADS=1 dtwm splits --clips benchmarks/out/smoke/clips --seed 0 --session-heldout-max-clips 4
# channel statistics (train reads <clips>/channel_stats.json) and contact table
OMP_NUM_THREADS=1 dtwm stats --clips benchmarks/out/smoke/clips --out benchmarks/out/smoke/clips --no-progress
# dtwm run 1: seed 0
OMP_NUM_THREADS=1 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/smoke/configs/tiny-dtwm.json --clips benchmarks/out/smoke/clips --out benchmarks/out/smoke/runs/dtwm/run1 --steps 20 --no-progress --batch-size 2 --seed 0
# control run 1: seed 0
OMP_NUM_THREADS=1 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/smoke/configs/tiny-control.json --clips benchmarks/out/smoke/clips --out benchmarks/out/smoke/runs/control/run1 --steps 20 --no-progress --batch-size 2 --seed 0
# touchworld run 1: seed 0
OMP_NUM_THREADS=1 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/smoke/configs/tiny-touchworld.json --clips benchmarks/out/smoke/clips --out benchmarks/out/smoke/runs/touchworld/run1 --steps 20 --no-progress --batch-size 2 --seed 0
# vtwm run 1: seed 0
OMP_NUM_THREADS=1 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/smoke/configs/tiny-vtwm.json --clips benchmarks/out/smoke/clips --out benchmarks/out/smoke/runs/vtwm/run1 --steps 20 --no-progress --batch-size 2 --seed 0
# feelworld run 1: seed 0
OMP_NUM_THREADS=1 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/smoke/configs/tiny-feelworld.json --clips benchmarks/out/smoke/clips --out benchmarks/out/smoke/runs/feelworld/run1 --steps 20 --no-progress --batch-size 2 --seed 0
# --- 2026-12-12T15:26:19: 20 steps, 1 runs
# feelworld run 1: seed 0
OMP_NUM_THREADS=1 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/smoke/configs/tiny-feelworld.json --clips benchmarks/out/smoke/clips --out benchmarks/out/smoke/runs/feelworld/run1 --steps 20 --no-progress --batch-size 2 --seed 0
# taxel_contact run 1: seed 0
OMP_NUM_THREADS=1 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/smoke/configs/tiny-taxel_contact.json --clips benchmarks/out/smoke/clips --out benchmarks/out/smoke/runs/taxel_contact/run1 --steps 20 --no-progress --batch-size 2 --seed 0
# contact_bit run 1: seed 0
OMP_NUM_THREADS=1 python benchmarks/reproduce_synthetic.py seeded-train --init-seed 0 -- train --config benchmarks/out/smoke/configs/tiny-contact_bit.json --clips benchmarks/out/smoke/clips --out benchmarks/out/smoke/runs/contact_bit/run1 --steps 20 --no-progress --batch-size 2 --seed 0
# dtwm run 1
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/smoke/runs/dtwm/run1 --clips benchmarks/out/smoke/clips --split session_heldout --out benchmarks/out/smoke/eval/step20/dtwm/run1 --model dtwm --run 1 --seed 0 --threads 1 --set num_inference_steps=4 --random-lpips-backbone
# control run 1
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/smoke/runs/control/run1 --clips benchmarks/out/smoke/clips --split session_heldout --out benchmarks/out/smoke/eval/step20/control/run1 --model control --run 1 --seed 0 --threads 1 --set num_inference_steps=4 --random-lpips-backbone
# touchworld run 1
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/smoke/runs/touchworld/run1 --clips benchmarks/out/smoke/clips --split session_heldout --out benchmarks/out/smoke/eval/step20/touchworld/run1 --model touchworld --run 1 --seed 0 --threads 1 --set num_inference_steps=4 --random-lpips-backbone
# vtwm run 1
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/smoke/runs/vtwm/run1 --clips benchmarks/out/smoke/clips --split session_heldout --out benchmarks/out/smoke/eval/step20/vtwm/run1 --model vtwm --run 1 --seed 0 --threads 1 --set num_inference_steps=4 --random-lpips-backbone
# feelworld run 1
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/smoke/runs/feelworld/run1 --clips benchmarks/out/smoke/clips --split session_heldout --out benchmarks/out/smoke/eval/step20/feelworld/run1 --model feelworld --run 1 --seed 0 --threads 1 --set num_inference_steps=4 --random-lpips-backbone
# taxel_contact run 1
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/smoke/runs/taxel_contact/run1 --clips benchmarks/out/smoke/clips --split session_heldout --out benchmarks/out/smoke/eval/step20/taxel_contact/run1 --model taxel_contact --run 1 --seed 0 --threads 1 --set num_inference_steps=4 --random-lpips-backbone
# contact_bit run 1
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/smoke/runs/contact_bit/run1 --clips benchmarks/out/smoke/clips --split session_heldout --out benchmarks/out/smoke/eval/step20/contact_bit/run1 --model contact_bit --run 1 --seed 0 --threads 1 --set num_inference_steps=4 --random-lpips-backbone
# pathway_off run 1
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/smoke/runs/dtwm/run1 --clips benchmarks/out/smoke/clips --split session_heldout --out benchmarks/out/smoke/eval/step20/pathway_off/run1 --model pathway_off --run 1 --seed 0 --threads 1 --set num_inference_steps=4 --set tactile_scale=0 --random-lpips-backbone
# the paper's table layouts
OMP_NUM_THREADS=1 dtwm tables --scores docs/results/smoke/scores/dtwm_run1.csv docs/results/smoke/scores/control_run1.csv docs/results/smoke/scores/touchworld_run1.csv docs/results/smoke/scores/vtwm_run1.csv docs/results/smoke/scores/feelworld_run1.csv docs/results/smoke/scores/taxel_contact_run1.csv docs/results/smoke/scores/contact_bit_run1.csv docs/results/smoke/scores/pathway_off_run1.csv --out docs/results/smoke/tables --spec docs/results/smoke/table_spec.json

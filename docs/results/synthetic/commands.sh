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

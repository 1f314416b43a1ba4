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

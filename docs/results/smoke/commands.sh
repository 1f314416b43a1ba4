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

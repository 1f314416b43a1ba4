# --- 2026-12-12T16:29:41: 600 steps, 2 runs
# synthetic corpus
OMP_NUM_THREADS=2 dtwm synth --out benchmarks/out/synthetic_small/corpus --episodes 40 --seed 0 --frames-per-episode 150:400 --overwrite
# 49-frame clips
OMP_NUM_THREADS=2 dtwm clips --corpus benchmarks/out/synthetic_small/corpus --out benchmarks/out/synthetic_small/clips --overwrite --no-progress

# --- 2026-12-22T02:38:02: 1200 steps, 5 runs of DTWM/control, 3 of the others
# synthetic corpus
OMP_NUM_THREADS=2 dtwm synth --out /work/runs/synthetic_v2_work/corpus --episodes 60 --seed 0 --frames-per-episode 150:400 --overwrite
# 49-frame clips
OMP_NUM_THREADS=2 dtwm clips --corpus /work/runs/synthetic_v2_work/corpus --out /work/runs/synthetic_v2_work/clips --overwrite --no-progress
# splits; the held-out split is subsampled to 40 clips
OMP_NUM_THREADS=2 dtwm splits --clips /work/runs/synthetic_v2_work/clips --seed 0 --session-heldout-max-clips 40
# channel statistics (train reads <clips>/channel_stats.json) and contact table
OMP_NUM_THREADS=2 dtwm stats --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/clips --no-progress
# dtwm run 1: seed 0
OMP_NUM_THREADS=2 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 0 -- train --config /work/runs/synthetic_v2_work/configs/tiny-dtwm.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/dtwm/run1 --steps 1200 --no-progress --batch-size 2 --seed 0
# --- 2026-12-22T02:45:13: 1200 steps, 5 runs of DTWM/control, 3 of the others
# dtwm run 1: seed 0
OMP_NUM_THREADS=2 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 0 -- train --config /work/runs/synthetic_v2_work/configs/tiny-dtwm.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/dtwm/run1 --steps 1200 --no-progress --batch-size 2 --seed 0
# --- 2026-12-22T02:50:03: 1200 steps, 5 runs of DTWM/control, 3 of the others
# dtwm run 1: seed 0 (resumed from step 500)
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 0 -- train --resume /work/runs/synthetic_v2_work/runs/dtwm/run1/checkpoints/step-000500 --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/dtwm/run1 --steps 1200 --no-progress
# control run 1: seed 0
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 0 -- train --config /work/runs/synthetic_v2_work/configs/tiny-control.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/control/run1 --steps 1200 --no-progress --batch-size 2 --seed 0
# touchworld run 1: seed 0
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 0 -- train --config /work/runs/synthetic_v2_work/configs/tiny-touchworld.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/touchworld/run1 --steps 1200 --no-progress --batch-size 2 --seed 0
# vtwm run 1: seed 0
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 0 -- train --config /work/runs/synthetic_v2_work/configs/tiny-vtwm.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/vtwm/run1 --steps 1200 --no-progress --batch-size 2 --seed 0
# --- 2026-12-22T03:01:43: moved to --out docs/results/synthetic_v2 (the runner now records scores and timings there); same experiment, resumed
# --- 2026-12-22T03:01:44: 1200 steps, 5 runs of DTWM/control, 3 of the others
# touchworld run 1: seed 0 (resumed from step 500)
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 0 -- train --resume /work/runs/synthetic_v2_work/runs/touchworld/run1/checkpoints/step-000500 --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/touchworld/run1 --steps 1200 --no-progress
# vtwm run 1: seed 0 (resumed from step 500)
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 0 -- train --resume /work/runs/synthetic_v2_work/runs/vtwm/run1/checkpoints/step-000500 --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/vtwm/run1 --steps 1200 --no-progress
# feelworld run 1: seed 0
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 0 -- train --config /work/runs/synthetic_v2_work/configs/tiny-feelworld.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/feelworld/run1 --steps 1200 --no-progress --batch-size 2 --seed 0
# --- 2026-12-22T03:06:50: restarted with DTWM and the control first (schedule order), same experiment
# --- 2026-12-22T03:06:51: 1200 steps, 5 runs of DTWM/control, 3 of the others
# control run 1
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/control/run1 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/control/run1 --model control --run 1 --seed 0 --threads 1 --random-lpips-backbone
# dtwm run 1
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/dtwm/run1 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/dtwm/run1 --model dtwm --run 1 --seed 0 --threads 1 --blur-sigmas 3.0 --random-lpips-backbone
# pathway_off run 1
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/dtwm/run1 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/pathway_off/run1 --model pathway_off --run 1 --seed 0 --threads 1 --set tactile_scale=0 --random-lpips-backbone
# dtwm run 2: seed 1
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 1 -- train --config /work/runs/synthetic_v2_work/configs/tiny-dtwm.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/dtwm/run2 --steps 1200 --no-progress --batch-size 2 --seed 1
# --- 2026-12-22T03:15:33: restarted with the held-frame baseline evaluation added (same experiment)
# --- 2026-12-22T03:15:33: 1200 steps, 5 runs of DTWM/control, 3 of the others
# pathway_off run 1
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/dtwm/run1 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/pathway_off/run1 --model pathway_off --run 1 --seed 0 --threads 1 --set tactile_scale=0 --random-lpips-backbone
# the held frame: frame K repeated, no model
OMP_NUM_THREADS=1 dtwm eval --baseline held_frame --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/held_frame --threads 1 --random-lpips-backbone
# dtwm run 2: seed 1
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 1 -- train --config /work/runs/synthetic_v2_work/configs/tiny-dtwm.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/dtwm/run2 --steps 1200 --no-progress --batch-size 2 --seed 1
# control run 2: seed 1
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 1 -- train --config /work/runs/synthetic_v2_work/configs/tiny-control.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/control/run2 --steps 1200 --no-progress --batch-size 2 --seed 1
# --- note: the experiment was paused (SIGSTOP) 03:16:10-03:24:45 for a clean-clone test run; the wall times of eval/step1200/pathway_off/run1, eval/held_frame and train/dtwm/run2, train/control/run2 include that pause
# dtwm run 2
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/dtwm/run2 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/dtwm/run2 --model dtwm --run 2 --seed 0 --threads 1 --blur-sigmas 3.0 --random-lpips-backbone
# --- 2026-12-22T03:35:36: restarted; recorded.json now also fingerprints the held-out clip list (the same settings, the list hashed from this corpus)
# --- 2026-12-22T03:35:36: 1200 steps, 5 runs of DTWM/control, 3 of the others
# control run 2: seed 1 (resumed from step 1000)
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 1 -- train --resume /work/runs/synthetic_v2_work/runs/control/run2/checkpoints/step-001000 --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/control/run2 --steps 1200 --no-progress
# dtwm run 2
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/dtwm/run2 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/dtwm/run2 --model dtwm --run 2 --seed 0 --threads 1 --blur-sigmas 3.0 --random-lpips-backbone
# control run 2
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/control/run2 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/control/run2 --model control --run 2 --seed 0 --threads 1 --random-lpips-backbone
# pathway_off run 2
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/dtwm/run2 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/pathway_off/run2 --model pathway_off --run 2 --seed 0 --threads 1 --set tactile_scale=0 --random-lpips-backbone
# dtwm run 3: seed 2
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 2 -- train --config /work/runs/synthetic_v2_work/configs/tiny-dtwm.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/dtwm/run3 --steps 1200 --no-progress --batch-size 2 --seed 2
# control run 3: seed 2
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 2 -- train --config /work/runs/synthetic_v2_work/configs/tiny-control.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/control/run3 --steps 1200 --no-progress --batch-size 2 --seed 2
# dtwm run 3
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/dtwm/run3 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/dtwm/run3 --model dtwm --run 3 --seed 0 --threads 1 --blur-sigmas 3.0 --random-lpips-backbone
# control run 3
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/control/run3 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/control/run3 --model control --run 3 --seed 0 --threads 1 --random-lpips-backbone
# pathway_off run 3
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/dtwm/run3 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/pathway_off/run3 --model pathway_off --run 3 --seed 0 --threads 1 --set tactile_scale=0 --random-lpips-backbone
# dtwm run 4: seed 3
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 3 -- train --config /work/runs/synthetic_v2_work/configs/tiny-dtwm.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/dtwm/run4 --steps 1200 --no-progress --batch-size 2 --seed 3
# control run 4: seed 3
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 3 -- train --config /work/runs/synthetic_v2_work/configs/tiny-control.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/control/run4 --steps 1200 --no-progress --batch-size 2 --seed 3
# dtwm run 4
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/dtwm/run4 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/dtwm/run4 --model dtwm --run 4 --seed 0 --threads 1 --blur-sigmas 3.0 --random-lpips-backbone
# control run 4
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/control/run4 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/control/run4 --model control --run 4 --seed 0 --threads 1 --random-lpips-backbone
# pathway_off run 4
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/dtwm/run4 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/pathway_off/run4 --model pathway_off --run 4 --seed 0 --threads 1 --set tactile_scale=0 --random-lpips-backbone
# dtwm run 5: seed 4
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 4 -- train --config /work/runs/synthetic_v2_work/configs/tiny-dtwm.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/dtwm/run5 --steps 1200 --no-progress --batch-size 2 --seed 4
# control run 5: seed 4
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 4 -- train --config /work/runs/synthetic_v2_work/configs/tiny-control.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/control/run5 --steps 1200 --no-progress --batch-size 2 --seed 4
# dtwm run 5
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/dtwm/run5 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/dtwm/run5 --model dtwm --run 5 --seed 0 --threads 1 --blur-sigmas 3.0 --random-lpips-backbone
# control run 5
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/control/run5 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/control/run5 --model control --run 5 --seed 0 --threads 1 --random-lpips-backbone
# pathway_off run 5
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/dtwm/run5 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/pathway_off/run5 --model pathway_off --run 5 --seed 0 --threads 1 --set tactile_scale=0 --random-lpips-backbone
# touchworld run 1: seed 0 (resumed from step 1000)
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 0 -- train --resume /work/runs/synthetic_v2_work/runs/touchworld/run1/checkpoints/step-001000 --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/touchworld/run1 --steps 1200 --no-progress
# feelworld run 1: seed 0
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 0 -- train --config /work/runs/synthetic_v2_work/configs/tiny-feelworld.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/feelworld/run1 --steps 1200 --no-progress --batch-size 2 --seed 0
# taxel_contact run 1: seed 0
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 0 -- train --config /work/runs/synthetic_v2_work/configs/tiny-taxel_contact.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/taxel_contact/run1 --steps 1200 --no-progress --batch-size 2 --seed 0
# contact_bit run 1: seed 0
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 0 -- train --config /work/runs/synthetic_v2_work/configs/tiny-contact_bit.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/contact_bit/run1 --steps 1200 --no-progress --batch-size 2 --seed 0
# touchworld run 1
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/touchworld/run1 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/touchworld/run1 --model touchworld --run 1 --seed 0 --threads 1 --random-lpips-backbone
# vtwm run 1
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/vtwm/run1 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/vtwm/run1 --model vtwm --run 1 --seed 0 --threads 1 --random-lpips-backbone
# feelworld run 1
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/feelworld/run1 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/feelworld/run1 --model feelworld --run 1 --seed 0 --threads 1 --random-lpips-backbone
# taxel_contact run 1
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/taxel_contact/run1 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/taxel_contact/run1 --model taxel_contact --run 1 --seed 0 --threads 1 --random-lpips-backbone
# contact_bit run 1
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/contact_bit/run1 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/contact_bit/run1 --model contact_bit --run 1 --seed 0 --threads 1 --random-lpips-backbone
# touchworld run 2: seed 1
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 1 -- train --config /work/runs/synthetic_v2_work/configs/tiny-touchworld.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/touchworld/run2 --steps 1200 --no-progress --batch-size 2 --seed 1
# vtwm run 2: seed 1
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 1 -- train --config /work/runs/synthetic_v2_work/configs/tiny-vtwm.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/vtwm/run2 --steps 1200 --no-progress --batch-size 2 --seed 1
# --- 2026-12-22T04:46:05: the analysis of the seeds finished so far (DTWM, control, pathway_off 1-5; the other variants 1), while the run goes on:
# --- 2026-12-22T04:46:06: 1200 steps, 5 runs of DTWM/control, 1 of the others
# the paper's table layouts, all clips and per stratum
OMP_NUM_THREADS=1 dtwm tables --scores docs/results/synthetic_v2/scores/dtwm_run1.csv docs/results/synthetic_v2/scores/control_run1.csv docs/results/synthetic_v2/scores/touchworld_run1.csv docs/results/synthetic_v2/scores/vtwm_run1.csv docs/results/synthetic_v2/scores/feelworld_run1.csv docs/results/synthetic_v2/scores/taxel_contact_run1.csv docs/results/synthetic_v2/scores/contact_bit_run1.csv docs/results/synthetic_v2/scores/dtwm_run2.csv docs/results/synthetic_v2/scores/control_run2.csv docs/results/synthetic_v2/scores/dtwm_run3.csv docs/results/synthetic_v2/scores/control_run3.csv docs/results/synthetic_v2/scores/dtwm_run4.csv docs/results/synthetic_v2/scores/control_run4.csv docs/results/synthetic_v2/scores/dtwm_run5.csv docs/results/synthetic_v2/scores/control_run5.csv docs/results/synthetic_v2/scores/pathway_off_run1.csv docs/results/synthetic_v2/scores/pathway_off_run2.csv docs/results/synthetic_v2/scores/pathway_off_run3.csv docs/results/synthetic_v2/scores/pathway_off_run4.csv docs/results/synthetic_v2/scores/pathway_off_run5.csv --out docs/results/synthetic_v2/tables --spec docs/results/synthetic_v2/table_spec.json --split-list touch_relevant=docs/results/synthetic_v2/strata/touch_relevant.txt --split-list nothing_happens=docs/results/synthetic_v2/strata/nothing_happens.txt
# the same layouts on run 1 of every model (one seed: variants trained once compare fairly)
OMP_NUM_THREADS=1 dtwm tables --scores docs/results/synthetic_v2/scores/dtwm_run1.csv docs/results/synthetic_v2/scores/control_run1.csv docs/results/synthetic_v2/scores/touchworld_run1.csv docs/results/synthetic_v2/scores/vtwm_run1.csv docs/results/synthetic_v2/scores/feelworld_run1.csv docs/results/synthetic_v2/scores/taxel_contact_run1.csv docs/results/synthetic_v2/scores/contact_bit_run1.csv docs/results/synthetic_v2/scores/pathway_off_run1.csv --out docs/results/synthetic_v2/tables_run1 --spec docs/results/synthetic_v2/table_spec.json --split-list touch_relevant=docs/results/synthetic_v2/strata/touch_relevant.txt --split-list nothing_happens=docs/results/synthetic_v2/strata/nothing_happens.txt
# feelworld run 2: seed 1
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 1 -- train --config /work/runs/synthetic_v2_work/configs/tiny-feelworld.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/feelworld/run2 --steps 1200 --no-progress --batch-size 2 --seed 1
# --- 2026-12-22T04:53:03: the same analysis again, now keeping each checkpoint's weight norms in training_logs/*.norms.json:
# --- 2026-12-22T04:53:03: 1200 steps, 5 runs of DTWM/control, 1 of the others
# the paper's table layouts, all clips and per stratum
OMP_NUM_THREADS=1 dtwm tables --scores docs/results/synthetic_v2/scores/dtwm_run1.csv docs/results/synthetic_v2/scores/control_run1.csv docs/results/synthetic_v2/scores/touchworld_run1.csv docs/results/synthetic_v2/scores/vtwm_run1.csv docs/results/synthetic_v2/scores/feelworld_run1.csv docs/results/synthetic_v2/scores/taxel_contact_run1.csv docs/results/synthetic_v2/scores/contact_bit_run1.csv docs/results/synthetic_v2/scores/dtwm_run2.csv docs/results/synthetic_v2/scores/control_run2.csv docs/results/synthetic_v2/scores/dtwm_run3.csv docs/results/synthetic_v2/scores/control_run3.csv docs/results/synthetic_v2/scores/dtwm_run4.csv docs/results/synthetic_v2/scores/control_run4.csv docs/results/synthetic_v2/scores/dtwm_run5.csv docs/results/synthetic_v2/scores/control_run5.csv docs/results/synthetic_v2/scores/pathway_off_run1.csv docs/results/synthetic_v2/scores/pathway_off_run2.csv docs/results/synthetic_v2/scores/pathway_off_run3.csv docs/results/synthetic_v2/scores/pathway_off_run4.csv docs/results/synthetic_v2/scores/pathway_off_run5.csv --out docs/results/synthetic_v2/tables --spec docs/results/synthetic_v2/table_spec.json --split-list touch_relevant=docs/results/synthetic_v2/strata/touch_relevant.txt --split-list nothing_happens=docs/results/synthetic_v2/strata/nothing_happens.txt
# the same layouts on run 1 of every model (one seed: variants trained once compare fairly)
OMP_NUM_THREADS=1 dtwm tables --scores docs/results/synthetic_v2/scores/dtwm_run1.csv docs/results/synthetic_v2/scores/control_run1.csv docs/results/synthetic_v2/scores/touchworld_run1.csv docs/results/synthetic_v2/scores/vtwm_run1.csv docs/results/synthetic_v2/scores/feelworld_run1.csv docs/results/synthetic_v2/scores/taxel_contact_run1.csv docs/results/synthetic_v2/scores/contact_bit_run1.csv docs/results/synthetic_v2/scores/pathway_off_run1.csv --out docs/results/synthetic_v2/tables_run1 --spec docs/results/synthetic_v2/table_spec.json --split-list touch_relevant=docs/results/synthetic_v2/strata/touch_relevant.txt --split-list nothing_happens=docs/results/synthetic_v2/strata/nothing_happens.txt
# taxel_contact run 2: seed 1
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 1 -- train --config /work/runs/synthetic_v2_work/configs/tiny-taxel_contact.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/taxel_contact/run2 --steps 1200 --no-progress --batch-size 2 --seed 1
# contact_bit run 2: seed 1
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 1 -- train --config /work/runs/synthetic_v2_work/configs/tiny-contact_bit.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/contact_bit/run2 --steps 1200 --no-progress --batch-size 2 --seed 1
# touchworld run 2
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/touchworld/run2 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/touchworld/run2 --model touchworld --run 2 --seed 0 --threads 1 --random-lpips-backbone
# vtwm run 2
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/vtwm/run2 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/vtwm/run2 --model vtwm --run 2 --seed 0 --threads 1 --random-lpips-backbone
# feelworld run 2
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/feelworld/run2 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/feelworld/run2 --model feelworld --run 2 --seed 0 --threads 1 --random-lpips-backbone
# taxel_contact run 2
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/taxel_contact/run2 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/taxel_contact/run2 --model taxel_contact --run 2 --seed 0 --threads 1 --random-lpips-backbone
# contact_bit run 2
OMP_NUM_THREADS=1 dtwm eval --checkpoint /work/runs/synthetic_v2_work/runs/contact_bit/run2 --clips /work/runs/synthetic_v2_work/clips --split session_heldout --out /work/runs/synthetic_v2_work/eval/step1200/contact_bit/run2 --model contact_bit --run 2 --seed 0 --threads 1 --random-lpips-backbone
# touchworld run 3: seed 2
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 2 -- train --config /work/runs/synthetic_v2_work/configs/tiny-touchworld.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/touchworld/run3 --steps 1200 --no-progress --batch-size 2 --seed 2
# vtwm run 3: seed 2
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 2 -- train --config /work/runs/synthetic_v2_work/configs/tiny-vtwm.json --clips /work/runs/synthetic_v2_work/clips --out /work/runs/synthetic_v2_work/runs/vtwm/run3 --steps 1200 --no-progress --batch-size 2 --seed 2
# --- 2026-12-22T05:15:24: the analysis with the variants' run 2 (DTWM, control, pathway_off 1-5; the other variants 1-2):
# --- 2026-12-22T05:15:24: 1200 steps, 5 runs of DTWM/control, 2 of the others
# the paper's table layouts, all clips and per stratum
OMP_NUM_THREADS=1 dtwm tables --scores docs/results/synthetic_v2/scores/dtwm_run1.csv docs/results/synthetic_v2/scores/control_run1.csv docs/results/synthetic_v2/scores/touchworld_run1.csv docs/results/synthetic_v2/scores/vtwm_run1.csv docs/results/synthetic_v2/scores/feelworld_run1.csv docs/results/synthetic_v2/scores/taxel_contact_run1.csv docs/results/synthetic_v2/scores/contact_bit_run1.csv docs/results/synthetic_v2/scores/dtwm_run2.csv docs/results/synthetic_v2/scores/control_run2.csv docs/results/synthetic_v2/scores/touchworld_run2.csv docs/results/synthetic_v2/scores/vtwm_run2.csv docs/results/synthetic_v2/scores/feelworld_run2.csv docs/results/synthetic_v2/scores/taxel_contact_run2.csv docs/results/synthetic_v2/scores/contact_bit_run2.csv docs/results/synthetic_v2/scores/dtwm_run3.csv docs/results/synthetic_v2/scores/control_run3.csv docs/results/synthetic_v2/scores/dtwm_run4.csv docs/results/synthetic_v2/scores/control_run4.csv docs/results/synthetic_v2/scores/dtwm_run5.csv docs/results/synthetic_v2/scores/control_run5.csv docs/results/synthetic_v2/scores/pathway_off_run1.csv docs/results/synthetic_v2/scores/pathway_off_run2.csv docs/results/synthetic_v2/scores/pathway_off_run3.csv docs/results/synthetic_v2/scores/pathway_off_run4.csv docs/results/synthetic_v2/scores/pathway_off_run5.csv --out docs/results/synthetic_v2/tables --spec docs/results/synthetic_v2/table_spec.json --split-list touch_relevant=docs/results/synthetic_v2/strata/touch_relevant.txt --split-list nothing_happens=docs/results/synthetic_v2/strata/nothing_happens.txt
# the same layouts on run 1 of every model (one seed: variants trained once compare fairly)
OMP_NUM_THREADS=1 dtwm tables --scores docs/results/synthetic_v2/scores/dtwm_run1.csv docs/results/synthetic_v2/scores/control_run1.csv docs/results/synthetic_v2/scores/touchworld_run1.csv docs/results/synthetic_v2/scores/vtwm_run1.csv docs/results/synthetic_v2/scores/feelworld_run1.csv docs/results/synthetic_v2/scores/taxel_contact_run1.csv docs/results/synthetic_v2/scores/contact_bit_run1.csv docs/results/synthetic_v2/scores/pathway_off_run1.csv --out docs/results/synthetic_v2/tables_run1 --spec docs/results/synthetic_v2/table_spec.json --split-list touch_relevant=docs/results/synthetic_v2/strata/touch_relevant.txt --split-list nothing_happens=docs/results/synthetic_v2/strata/nothing_happens.txt
# --- 2026-12-22T05:16:27: stopped at the session's end (TouchWorld and VT-WM run 3 training; they restart from scratch on a fresh machine)
# --- 2026-12-22T05:37:47: 1200 steps, 5 runs of DTWM/control, 3 of the others
# synthetic corpus
OMP_NUM_THREADS=1 dtwm synth --out benchmarks/out/synthetic_v2/corpus --episodes 60 --seed 0 --frames-per-episode 150:400 --overwrite
# 49-frame clips
OMP_NUM_THREADS=1 dtwm clips --corpus benchmarks/out/synthetic_v2/corpus --out benchmarks/out/synthetic_v2/clips --overwrite --no-progress
# splits; the held-out split is subsampled to 40 clips
OMP_NUM_THREADS=1 dtwm splits --clips benchmarks/out/synthetic_v2/clips --seed 0 --session-heldout-max-clips 40
# channel statistics (train reads <clips>/channel_stats.json) and contact table
OMP_NUM_THREADS=1 dtwm stats --clips benchmarks/out/synthetic_v2/clips --out benchmarks/out/synthetic_v2/clips --no-progress
# touchworld run 3: seed 2
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 2 -- train --config benchmarks/out/synthetic_v2/configs/tiny-touchworld.json --clips benchmarks/out/synthetic_v2/clips --out benchmarks/out/synthetic_v2/runs/touchworld/run3 --steps 1200 --no-progress --batch-size 2 --seed 2
# vtwm run 3: seed 2
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 2 -- train --config benchmarks/out/synthetic_v2/configs/tiny-vtwm.json --clips benchmarks/out/synthetic_v2/clips --out benchmarks/out/synthetic_v2/runs/vtwm/run3 --steps 1200 --no-progress --batch-size 2 --seed 2
# feelworld run 3: seed 2
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 2 -- train --config benchmarks/out/synthetic_v2/configs/tiny-feelworld.json --clips benchmarks/out/synthetic_v2/clips --out benchmarks/out/synthetic_v2/runs/feelworld/run3 --steps 1200 --no-progress --batch-size 2 --seed 2
# taxel_contact run 3: seed 2
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 2 -- train --config benchmarks/out/synthetic_v2/configs/tiny-taxel_contact.json --clips benchmarks/out/synthetic_v2/clips --out benchmarks/out/synthetic_v2/runs/taxel_contact/run3 --steps 1200 --no-progress --batch-size 2 --seed 2
# contact_bit run 3: seed 2
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 2 -- train --config benchmarks/out/synthetic_v2/configs/tiny-contact_bit.json --clips benchmarks/out/synthetic_v2/clips --out benchmarks/out/synthetic_v2/runs/contact_bit/run3 --steps 1200 --no-progress --batch-size 2 --seed 2
# touchworld run 3
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/synthetic_v2/runs/touchworld/run3 --clips benchmarks/out/synthetic_v2/clips --split session_heldout --out benchmarks/out/synthetic_v2/eval/step1200/touchworld/run3 --model touchworld --run 3 --seed 0 --threads 1 --random-lpips-backbone
# vtwm run 3
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/synthetic_v2/runs/vtwm/run3 --clips benchmarks/out/synthetic_v2/clips --split session_heldout --out benchmarks/out/synthetic_v2/eval/step1200/vtwm/run3 --model vtwm --run 3 --seed 0 --threads 1 --random-lpips-backbone
# feelworld run 3
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/synthetic_v2/runs/feelworld/run3 --clips benchmarks/out/synthetic_v2/clips --split session_heldout --out benchmarks/out/synthetic_v2/eval/step1200/feelworld/run3 --model feelworld --run 3 --seed 0 --threads 1 --random-lpips-backbone
# taxel_contact run 3
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/synthetic_v2/runs/taxel_contact/run3 --clips benchmarks/out/synthetic_v2/clips --split session_heldout --out benchmarks/out/synthetic_v2/eval/step1200/taxel_contact/run3 --model taxel_contact --run 3 --seed 0 --threads 1 --random-lpips-backbone
# contact_bit run 3
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/synthetic_v2/runs/contact_bit/run3 --clips benchmarks/out/synthetic_v2/clips --split session_heldout --out benchmarks/out/synthetic_v2/eval/step1200/contact_bit/run3 --model contact_bit --run 3 --seed 0 --threads 1 --random-lpips-backbone
# the paper's table layouts, all clips and per stratum
OMP_NUM_THREADS=1 dtwm tables --scores docs/results/synthetic_v2/scores/dtwm_run1.csv docs/results/synthetic_v2/scores/control_run1.csv docs/results/synthetic_v2/scores/touchworld_run1.csv docs/results/synthetic_v2/scores/vtwm_run1.csv docs/results/synthetic_v2/scores/feelworld_run1.csv docs/results/synthetic_v2/scores/taxel_contact_run1.csv docs/results/synthetic_v2/scores/contact_bit_run1.csv docs/results/synthetic_v2/scores/dtwm_run2.csv docs/results/synthetic_v2/scores/control_run2.csv docs/results/synthetic_v2/scores/touchworld_run2.csv docs/results/synthetic_v2/scores/vtwm_run2.csv docs/results/synthetic_v2/scores/feelworld_run2.csv docs/results/synthetic_v2/scores/taxel_contact_run2.csv docs/results/synthetic_v2/scores/contact_bit_run2.csv docs/results/synthetic_v2/scores/dtwm_run3.csv docs/results/synthetic_v2/scores/control_run3.csv docs/results/synthetic_v2/scores/touchworld_run3.csv docs/results/synthetic_v2/scores/vtwm_run3.csv docs/results/synthetic_v2/scores/feelworld_run3.csv docs/results/synthetic_v2/scores/taxel_contact_run3.csv docs/results/synthetic_v2/scores/contact_bit_run3.csv docs/results/synthetic_v2/scores/dtwm_run4.csv docs/results/synthetic_v2/scores/control_run4.csv docs/results/synthetic_v2/scores/dtwm_run5.csv docs/results/synthetic_v2/scores/control_run5.csv docs/results/synthetic_v2/scores/pathway_off_run1.csv docs/results/synthetic_v2/scores/pathway_off_run2.csv docs/results/synthetic_v2/scores/pathway_off_run3.csv docs/results/synthetic_v2/scores/pathway_off_run4.csv docs/results/synthetic_v2/scores/pathway_off_run5.csv --out docs/results/synthetic_v2/tables --spec docs/results/synthetic_v2/table_spec.json --split-list touch_relevant=docs/results/synthetic_v2/strata/touch_relevant.txt --split-list nothing_happens=docs/results/synthetic_v2/strata/nothing_happens.txt
# the same layouts on run 1 of every model (one seed: variants trained once compare fairly)
OMP_NUM_THREADS=1 dtwm tables --scores docs/results/synthetic_v2/scores/dtwm_run1.csv docs/results/synthetic_v2/scores/control_run1.csv docs/results/synthetic_v2/scores/touchworld_run1.csv docs/results/synthetic_v2/scores/vtwm_run1.csv docs/results/synthetic_v2/scores/feelworld_run1.csv docs/results/synthetic_v2/scores/taxel_contact_run1.csv docs/results/synthetic_v2/scores/contact_bit_run1.csv docs/results/synthetic_v2/scores/pathway_off_run1.csv --out docs/results/synthetic_v2/tables_run1 --spec docs/results/synthetic_v2/table_spec.json --split-list touch_relevant=docs/results/synthetic_v2/strata/touch_relevant.txt --split-list nothing_happens=docs/results/synthetic_v2/strata/nothing_happens.txt
# --- 2026-12-22T07:51:24: 1200 steps, 10 runs of DTWM/control, 3 of the others
# synthetic corpus
OMP_NUM_THREADS=1 dtwm synth --out benchmarks/out/synthetic_v2/corpus --episodes 60 --seed 0 --frames-per-episode 150:400 --overwrite
# 49-frame clips
OMP_NUM_THREADS=1 dtwm clips --corpus benchmarks/out/synthetic_v2/corpus --out benchmarks/out/synthetic_v2/clips --overwrite --no-progress
# splits; the held-out split is subsampled to 40 clips
OMP_NUM_THREADS=1 dtwm splits --clips benchmarks/out/synthetic_v2/clips --seed 0 --session-heldout-max-clips 40
# channel statistics (train reads <clips>/channel_stats.json) and contact table
OMP_NUM_THREADS=1 dtwm stats --clips benchmarks/out/synthetic_v2/clips --out benchmarks/out/synthetic_v2/clips --no-progress
# dtwm run 6: seed 5
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 5 -- train --config benchmarks/out/synthetic_v2/configs/tiny-dtwm.json --clips benchmarks/out/synthetic_v2/clips --out benchmarks/out/synthetic_v2/runs/dtwm/run6 --steps 1200 --no-progress --batch-size 2 --seed 5
# control run 6: seed 5
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 5 -- train --config benchmarks/out/synthetic_v2/configs/tiny-control.json --clips benchmarks/out/synthetic_v2/clips --out benchmarks/out/synthetic_v2/runs/control/run6 --steps 1200 --no-progress --batch-size 2 --seed 5
# control run 6
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/synthetic_v2/runs/control/run6 --clips benchmarks/out/synthetic_v2/clips --split session_heldout --out benchmarks/out/synthetic_v2/eval/step1200/control/run6 --model control --run 6 --seed 0 --threads 1 --random-lpips-backbone --frames-size model
# dtwm run 6
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/synthetic_v2/runs/dtwm/run6 --clips benchmarks/out/synthetic_v2/clips --split session_heldout --out benchmarks/out/synthetic_v2/eval/step1200/dtwm/run6 --model dtwm --run 6 --seed 0 --threads 1 --blur-sigmas 3.0 --random-lpips-backbone --frames-size model
# pathway_off run 6
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/synthetic_v2/runs/dtwm/run6 --clips benchmarks/out/synthetic_v2/clips --split session_heldout --out benchmarks/out/synthetic_v2/eval/step1200/pathway_off/run6 --model pathway_off --run 6 --seed 0 --threads 1 --set tactile_scale=0 --random-lpips-backbone --frames-size model
# dtwm run 7: seed 6
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 6 -- train --config benchmarks/out/synthetic_v2/configs/tiny-dtwm.json --clips benchmarks/out/synthetic_v2/clips --out benchmarks/out/synthetic_v2/runs/dtwm/run7 --steps 1200 --no-progress --batch-size 2 --seed 6
# control run 7: seed 6
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 6 -- train --config benchmarks/out/synthetic_v2/configs/tiny-control.json --clips benchmarks/out/synthetic_v2/clips --out benchmarks/out/synthetic_v2/runs/control/run7 --steps 1200 --no-progress --batch-size 2 --seed 6
# dtwm run 7
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/synthetic_v2/runs/dtwm/run7 --clips benchmarks/out/synthetic_v2/clips --split session_heldout --out benchmarks/out/synthetic_v2/eval/step1200/dtwm/run7 --model dtwm --run 7 --seed 0 --threads 1 --blur-sigmas 3.0 --random-lpips-backbone --frames-size model
# control run 7
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/synthetic_v2/runs/control/run7 --clips benchmarks/out/synthetic_v2/clips --split session_heldout --out benchmarks/out/synthetic_v2/eval/step1200/control/run7 --model control --run 7 --seed 0 --threads 1 --random-lpips-backbone --frames-size model
# pathway_off run 7
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/synthetic_v2/runs/dtwm/run7 --clips benchmarks/out/synthetic_v2/clips --split session_heldout --out benchmarks/out/synthetic_v2/eval/step1200/pathway_off/run7 --model pathway_off --run 7 --seed 0 --threads 1 --set tactile_scale=0 --random-lpips-backbone --frames-size model
# dtwm run 8: seed 7
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 7 -- train --config benchmarks/out/synthetic_v2/configs/tiny-dtwm.json --clips benchmarks/out/synthetic_v2/clips --out benchmarks/out/synthetic_v2/runs/dtwm/run8 --steps 1200 --no-progress --batch-size 2 --seed 7
# control run 8: seed 7
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 7 -- train --config benchmarks/out/synthetic_v2/configs/tiny-control.json --clips benchmarks/out/synthetic_v2/clips --out benchmarks/out/synthetic_v2/runs/control/run8 --steps 1200 --no-progress --batch-size 2 --seed 7
# dtwm run 8
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/synthetic_v2/runs/dtwm/run8 --clips benchmarks/out/synthetic_v2/clips --split session_heldout --out benchmarks/out/synthetic_v2/eval/step1200/dtwm/run8 --model dtwm --run 8 --seed 0 --threads 1 --blur-sigmas 3.0 --random-lpips-backbone --frames-size model
# control run 8
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/synthetic_v2/runs/control/run8 --clips benchmarks/out/synthetic_v2/clips --split session_heldout --out benchmarks/out/synthetic_v2/eval/step1200/control/run8 --model control --run 8 --seed 0 --threads 1 --random-lpips-backbone --frames-size model
# pathway_off run 8
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/synthetic_v2/runs/dtwm/run8 --clips benchmarks/out/synthetic_v2/clips --split session_heldout --out benchmarks/out/synthetic_v2/eval/step1200/pathway_off/run8 --model pathway_off --run 8 --seed 0 --threads 1 --set tactile_scale=0 --random-lpips-backbone --frames-size model
# dtwm run 9: seed 8
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 8 -- train --config benchmarks/out/synthetic_v2/configs/tiny-dtwm.json --clips benchmarks/out/synthetic_v2/clips --out benchmarks/out/synthetic_v2/runs/dtwm/run9 --steps 1200 --no-progress --batch-size 2 --seed 8
# control run 9: seed 8
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 8 -- train --config benchmarks/out/synthetic_v2/configs/tiny-control.json --clips benchmarks/out/synthetic_v2/clips --out benchmarks/out/synthetic_v2/runs/control/run9 --steps 1200 --no-progress --batch-size 2 --seed 8
# dtwm run 9
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/synthetic_v2/runs/dtwm/run9 --clips benchmarks/out/synthetic_v2/clips --split session_heldout --out benchmarks/out/synthetic_v2/eval/step1200/dtwm/run9 --model dtwm --run 9 --seed 0 --threads 1 --blur-sigmas 3.0 --random-lpips-backbone --frames-size model
# control run 9
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/synthetic_v2/runs/control/run9 --clips benchmarks/out/synthetic_v2/clips --split session_heldout --out benchmarks/out/synthetic_v2/eval/step1200/control/run9 --model control --run 9 --seed 0 --threads 1 --random-lpips-backbone --frames-size model
# pathway_off run 9
OMP_NUM_THREADS=1 dtwm eval --checkpoint benchmarks/out/synthetic_v2/runs/dtwm/run9 --clips benchmarks/out/synthetic_v2/clips --split session_heldout --out benchmarks/out/synthetic_v2/eval/step1200/pathway_off/run9 --model pathway_off --run 9 --seed 0 --threads 1 --set tactile_scale=0 --random-lpips-backbone --frames-size model
# dtwm run 10: seed 9
OMP_NUM_THREADS=1 python -m benchmarks.reproduce_synthetic seeded-train --init-seed 9 -- train --config benchmarks/out/synthetic_v2/configs/tiny-dtwm.json --clips benchmarks/out/synthetic_v2/clips --out benchmarks/out/synthetic_v2/runs/dtwm/run10 --steps 1200 --no-progress --batch-size 2 --seed 9

#!/usr/bin/env bash
# Full-size check on one GPU, for whoever is lent one: one run, under 10 minutes on an H100.
# Needs no download and no weights: the full DTWM transformer (Wan2.2-TI2V-5B shape, 148 input
# channels, 30 blocks) and the Wan2.2 VAE are built from their configs with random bf16
# weights. benchmarks/gpu_check.py measures (docstring there; the FLOP floor: docs/GPU.md):
#   * one full forward (B=1, 13 latent frames = 2496 tokens) against its FLOP floor,
#   * the same under each SDPA backend (flash / efficient / cudnn / math),
#   * a 30-step CFG-6 prediction: naive, cached, batched, cached + batched,
#   * the few-step student path (1 / 2 / 4 steps, guidance folded),
#   * window -> 36 frames through Predictor.predict, VAE encode and decode included,
#   * torch.compile of the block loop, compile time apart,
#   * peak GPU memory per section,
# and writes OUT/gpu_check.json and OUT/gpu_check.md after every section (a run cut short keeps
# what it measured).
#
#   bash benchmarks/gpu_check.sh                       # OUT=gpu_check_out, .venv/bin/python else python3
#   OUT=$OUT PY=/path/to/python bash benchmarks/gpu_check.sh --budget 480
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PY:-}"
OUT="${OUT:-gpu_check_out}"
if [[ -z "$PY" ]]; then
  if [[ -x .venv/bin/python ]]; then PY=.venv/bin/python; else PY=python3; fi
fi
# Without the editable install, make the import names (dtwm_data, dtwm_model) resolve from a
# plain checkout: links to the source folders in a temporary folder on PYTHONPATH.
if ! "$PY" -c "import dtwm_model" 2>/dev/null; then
  links="$(mktemp -d)"
  trap 'rm -rf "$links"' EXIT
  ln -s "$PWD/data" "$links/dtwm_data"
  ln -s "$PWD/model" "$links/dtwm_model"
  export PYTHONPATH="$links${PYTHONPATH:+:$PYTHONPATH}"
fi
mkdir -p "$OUT"
command -v nvidia-smi >/dev/null && nvidia-smi --query-gpu=name,memory.total,driver_version,clocks.max.sm \
  --format=csv | tee "$OUT/nvidia-smi.csv" || true
# A hard stop 20 s past the script's own budget: the JSON written so far survives a kill.
timeout --signal=INT 560 "$PY" benchmarks/gpu_check.py --out "$OUT" "$@"

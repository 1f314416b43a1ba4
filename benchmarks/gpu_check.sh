#!/usr/bin/env bash
# Full-size check on one GPU, for whoever is lent one. Needs no download and no weights: the
# full DTWM transformer (Wan2.2-TI2V-5B shape, 148 input channels, 30 blocks) and the Wan2.2 VAE
# are built from their configs with random init in bf16. It prints
#   * one full forward (B=1, 13 latent frames = 2496 tokens),
#   * one 30-step prediction with CFG 6 both naive (no observed-block cache, branches
#     unbatched) and cached + batched, their ratio and the largest output difference,
#   * one VAE encode + decode of a 49-frame 384x512 clip,
#   * the peak GPU memory.
# Expected to fit an 80 GB card (H100) comfortably: ~10 GB of bf16 weights plus activations.
#
#   bash benchmarks/gpu_check.sh            # uses .venv/bin/python, else python3
#   PY=/path/to/python bash benchmarks/gpu_check.sh
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PY:-}"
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
command -v nvidia-smi >/dev/null && nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv || true
"$PY" - <<'PY'
import torch, diffusers, transformers
print(f"torch {torch.__version__} (CUDA {torch.version.cuda}), diffusers {diffusers.__version__}, "
      f"transformers {transformers.__version__}; cuda available: {torch.cuda.is_available()}")
assert torch.cuda.is_available(), "no CUDA device visible"
PY
"$PY" benchmarks/sampler.py --config full --device cuda --dtype bfloat16 --forward --with-codec "$@"

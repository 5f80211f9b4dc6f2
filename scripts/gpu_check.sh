#!/usr/bin/env bash
# The CUDA path, checked in one short run on a GPU machine (the `device` tool; about 8 minutes):
# warp-vs-CPU equivalence, warp env throughput at 1024 and 4096 worlds, training throughput on
# CUDA, and a 5-minute `--preset walk` on CUDA with its evaluation. Writes everything under
# ${OUT:-results/gpu}. Untested until a machine is lent (the README says so).
#   bash scripts/gpu_check.sh
set -uo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-results/gpu}
mkdir -p "$OUT"
PY=${PYTHON:-python3}
export PYTHONUNBUFFERED=1
log() { echo "== $* ($(date -u +%H:%M:%S))" | tee -a "$OUT/gpu_check.log"; }
run() { "$@" 2>&1 | tee -a "$OUT/gpu_check.log"; }
log "machine"; run nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv
run $PY -c "import torch, mujoco; print(torch.__version__, torch.cuda.is_available(), mujoco.__version__)"
log "warp equivalence"; run timeout 180 $PY -m pytest -q tests/test_warp_backend.py
log "bench env warp"; run timeout 120 $PY -m motionprior bench env --backend warp --sizes 1024 4096
log "bench train cuda"; run timeout 90 $PY -m motionprior bench train --device cuda \
  --json-out "$OUT/bench_train_cuda.json"
log "walk 5 min on cuda"; run timeout 400 $PY -m motionprior train --preset walk --device cuda \
  --max-minutes 5 --no-progress --out "$OUT/walk-cuda"
run timeout 60 $PY -m motionprior eval "$OUT/walk-cuda" --episodes 8 --seconds 10 \
  --out "$OUT/walk-cuda-eval.json"
log "done"

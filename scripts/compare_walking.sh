#!/usr/bin/env bash
# The powered comparison (issue 33), design in results/compare/walking/DESIGN.md: amp,
# adaptive, hierarchical and amp-data at 10 seeds, tracking at 3, every AMP arm trained on
# the walking task, 5M samples per run at 256 worlds x 16 steps. Resumable across machines:
# each finished run is git-committed under results/compare/walking/runs/, a start on a fresh
# clone continues with the rest (an interrupted run restarts: its optimiser checkpoint is not
# committed). About 20 minutes per run on a 2-core CPU machine; run it alone.
#   bash scripts/compare_walking.sh              # train what remains, then report
#   bash scripts/compare_walking.sh --report-only
set -euo pipefail
cd "$(dirname "$0")/.."
MP=${MOTIONPRIOR:-.venv/bin/motionprior}
OUT=${COMPARE_OUT:-results/compare/walking}
# the custom dataset is derived data (CMU captures from ../shared): rebuilt, never committed
if [[ " $* " != *" --report-only "* && " $* " != *" --reevaluate "* \
      && ! -f runs/cmu_walks.npz ]]; then
  mkdir -p runs
  "$MP" data build configs/datasets/cmu_walks.yaml -o runs/cmu_walks.npz
fi
exec "$MP" compare --variants amp,adaptive,hierarchical,amp-data,tracking \
  --task walking --num-envs 256 --seeds 10 --tracking-seeds 3 --budget 5M --dataset runs/cmu_walks.npz \
  --reference ../shared/data/protomotions/amp_humanoid_walk.npy \
              ../shared/data/deepmimic/motions/humanoid3d_long_walk3.txt \
  --design results/compare/walking/DESIGN.md --out "$OUT" --commit "$@"

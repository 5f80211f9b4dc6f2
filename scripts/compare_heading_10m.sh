#!/usr/bin/env bash
# The study's comparison (issue 14): 7 arms x 3 seeds x 10M samples on the heading task.
# Resumable across machines: each finished run is git-committed under
# results/compare/heading-10m/runs/, and a start on a fresh clone continues with the rest
# (an interrupted run restarts: its optimiser checkpoint is not committed). About an hour
# per run on a 2-core CPU machine; run it alone.
#   bash scripts/compare_heading_10m.sh              # train what remains, then report
#   bash scripts/compare_heading_10m.sh --report-only
#   bash scripts/compare_heading_10m.sh --reevaluate  # re-score with the current evaluator
# The noise budget borrows the checkpoint part from scripts/noise_amp_heading_10m.sh's run.
set -euo pipefail
cd "$(dirname "$0")/.."
MP=${MOTIONPRIOR:-.venv/bin/motionprior}
OUT=${COMPARE_OUT:-results/compare/heading-10m}  # e.g. main's folder when run from a worktree
# the custom dataset is derived data (CMU captures from ../shared): rebuilt, never committed
if [[ " $* " != *" --report-only "* && " $* " != *" --reevaluate "* \
      && ! -f runs/cmu_walks.npz ]]; then
  mkdir -p runs
  "$MP" data build configs/datasets/cmu_walks.yaml -o runs/cmu_walks.npz
fi
exec "$MP" compare \
  --variants amp,adaptive,hierarchical,adaptive-hierarchical,normadv,amp-data,tracking \
  --task heading --seeds 3 --budget 10M --dataset runs/cmu_walks.npz \
  --reference ../shared/data/protomotions/amp_humanoid_walk.npy \
              ../shared/data/deepmimic/motions/humanoid3d_long_walk3.txt \
  --noise-from "${NOISE_FROM:-results/noise/amp-heading-10m}" --out "$OUT" --commit "$@"

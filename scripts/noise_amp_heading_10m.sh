#!/usr/bin/env bash
# The checkpoint part of the noise budget (issue 29): one more amp run in heading-10m's exact
# setting (compare's amp arm on the heading task, 10M samples, 512 worlds; seed 3, a new draw),
# which keeps 5 slim policies over the last 10 % of its samples in runs/amp-s3/final/
# (gitignored) and evaluates them (eval_tail.json). About 30-60 min on 2 CPU cores; run it
# alone. heading-10m's report reads it with --noise-from.
#   bash scripts/noise_amp_heading_10m.sh               # train (or resume) and evaluate
#   bash scripts/noise_amp_heading_10m.sh --reevaluate  # evaluate a run trained elsewhere
set -euo pipefail
cd "$(dirname "$0")/.."
MP=${MOTIONPRIOR:-.venv/bin/motionprior}
OUT=${NOISE_OUT:-results/noise/amp-heading-10m}
exec "$MP" compare --variants amp --task heading --seeds 1 --first-seed 3 --budget 10M \
  --reference ../shared/data/protomotions/amp_humanoid_walk.npy \
              ../shared/data/deepmimic/motions/humanoid3d_long_walk3.txt \
  --out "$OUT" --commit "$@"

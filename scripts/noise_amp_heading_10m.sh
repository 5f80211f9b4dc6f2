#!/usr/bin/env bash
# The checkpoint part of the noise budget (issue 29): one more amp run in heading-10m's exact
# setting (its amp-s0 config, seed 3: a new draw), keeping 5 slim policies over the last 10 %
# of its 10M samples in runs/amp-s3/final/ (gitignored). About 30-60 min on 2 CPU cores; run
# it alone. Its final policies are then evaluated by the comparison (`--noise-from`):
#   bash scripts/compare_heading_10m.sh --report-only
set -euo pipefail
cd "$(dirname "$0")/.."
MP=${MOTIONPRIOR:-.venv/bin/motionprior}
OUT=${NOISE_OUT:-results/noise/amp-heading-10m}
"$MP" train --config results/compare/heading-10m/runs/amp-s0/config.yaml --seed 3 \
  --final-checkpoints 5 --final-span 0.1 --no-progress --out "$OUT/runs/amp-s3"

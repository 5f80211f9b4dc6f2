#!/usr/bin/env bash
# Package a finished `motionprior train --preset walk-ship --out RUN` run as checkpoints/walk:
# its small artifacts (slim policy, config, metrics, provenance), the final evaluation on seeds
# disjoint from the selection's, learning curves, and the README's results table (markdown).
#   bash scripts/ship_walk.sh runs/walk-ship > checkpoints/walk/eval.md
set -euo pipefail
cd "$(dirname "$0")/.."
run=${1:?usage: scripts/ship_walk.sh RUN_DIR}
mp=${MOTIONPRIOR:-.venv/bin/motionprior}
dest=checkpoints/walk
shared=../shared/data
rm -rf "$dest" && mkdir -p "$dest"
cp "$run/policy.pt" "$run/config.yaml" "$run/metrics.jsonl" "$run/provenance.json" "$dest/"
"$mp" plot "$run" -o "$dest/plots" >&2
"$mp" plot "$run" -o "$dest/plots_wall" --x wall >&2
refs=()
for f in "$shared/protomotions/amp_humanoid_walk.npy" "$shared/isaacgymenvs/amp_humanoid_walk.npy"; do
  [ -f "$f" ] && refs+=("$f")
done
"$mp" eval "$dest/policy.pt" --episodes 32 --seconds 20 --out "$dest/eval.json" \
  ${refs[@]:+--reference "${refs[@]}"} --markdown

#!/usr/bin/env bash
# The efficiency report's bench files, measured back to back on this machine (run it with
# nothing else on the cores): `bench train` of the walk on the code before issue 31 (BEFORE,
# its bench's own flags) and on this checkout, with the profile of `walk` and
# `walk-heading-hierarchical`; `bench physics` of the solver settings.
#   bash scripts/efficiency_bench.sh [BEFORE_COMMIT]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
before=${1:-e736905}
out=results/efficiency/bench
mkdir -p "$out"
EXP_COMMIT=$before bash scripts/exp.sh bench train --num-envs 256 --iterations 6 \
  --json-out "$out/train-walk-before.json" | tee "$out/train-walk-before.txt"
for preset in walk walk-heading-hierarchical; do
  bash scripts/exp.sh bench train --preset "$preset" --profile \
    --json-out "$out/train-$preset-after.json" | tee "$out/train-$preset-after.txt"
done
bash scripts/exp.sh bench physics --json-out "$out/physics.json" | tee "$out/physics.txt"

#!/usr/bin/env bash
# The efficiency study's runs, one after another, resumable on any machine from what is
# committed: each line of results/efficiency/queue.tsv is NAME<TAB>COMMIT<TAB>TRAIN ARGS; the
# run trains on a clean worktree of COMMIT (scripts/exp.sh) into results/efficiency/runs/NAME.
# A run with policy.pt is done and skipped; one with last.pt (killed) is resumed; then the
# run's small artifacts are committed (config, metrics, provenance, policy.pt).
#   bash scripts/efficiency_runs.sh [QUEUE]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
queue=${1:-results/efficiency/queue.tsv}
mkdir -p runs
while IFS=$'\t' read -r name commit args; do
  [[ -z "$name" || "$name" == \#* ]] && continue
  out=results/efficiency/runs/$name
  [[ -e "$out/policy.pt" ]] && continue
  echo "$(date -u +%FT%TZ) start $name ($commit): $args" >> runs/efficiency.log
  if [[ -e "$out/last.pt" ]]; then
    EXP_COMMIT=$commit bash scripts/exp.sh train --resume "$out" --no-progress \
      > "runs/eff-$name.log" 2>&1
  else
    # shellcheck disable=SC2086
    EXP_COMMIT=$commit bash scripts/exp.sh train $args --out "$out" --no-progress \
      > "runs/eff-$name.log" 2>&1
  fi
  echo "$(date -u +%FT%TZ) end $name" >> runs/efficiency.log
  git add "$out/config.yaml" "$out/metrics.jsonl" "$out/provenance.json" "$out/policy.pt"
  git commit -qm "efficiency run $name" -- "$out" || true
done < "$queue"

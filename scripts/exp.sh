#!/usr/bin/env bash
# Run `motionprior ARGS...` on a clean checkout of one commit while this one is edited: the
# code comes from a git worktree of EXP_COMMIT (default HEAD) under runs/, the command runs
# here (relative paths such as ../shared/data and results/ are this checkout's), and
# provenance records the worktree's clean commit. Works from any clone.
#   bash scripts/exp.sh train --preset walk --out runs/walk
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
commit=$(git -C "$root" rev-parse --short "${EXP_COMMIT:-HEAD}")
tree="$root/runs/exp-$commit"
if [ ! -d "$tree" ]; then
  mkdir -p "$root/runs"
  git -C "$root" worktree add --detach "$tree" "$commit" >/dev/null
fi
PYTHONPATH="$tree/src" exec "$root/.venv/bin/motionprior" "$@"

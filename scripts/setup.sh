#!/usr/bin/env bash
# Create or refresh the project's virtual environment (.venv), idempotently.
# torch is pinned through constraints.txt to the CPU build that lies on this machine's disk.
set -euo pipefail
cd "$(dirname "$0")/.."
# Debian packages for offscreen rendering and the headless-browser tests (quick when present).
bash scripts/install_viz_deps.sh >/dev/null || echo "warning: viz deps not installed; render/serve tests will skip" >&2
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
stamp=.venv/.motionprior-installed
want=$(cat pyproject.toml constraints.txt | sha256sum | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ] || ! .venv/bin/python -c "import motionprior, torch, mujoco" 2>/dev/null; then
  .venv/bin/pip install -q -c constraints.txt torch==2.13.0
  .venv/bin/pip install -q -c constraints.txt -e ".[dev,clips]"
  echo "$want" > "$stamp"
fi

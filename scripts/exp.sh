#!/usr/bin/env bash
# Run `motionprior ARGS...` from the experiment worktree /work/exp (a clean checkout of a
# fixed commit), so runs record a clean commit while /work/main is being edited.
cd /work/exp && PYTHONPATH=/work/exp/src exec /work/main/.venv/bin/motionprior "$@"

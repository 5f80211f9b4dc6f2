"""Provenance of a run: one segment per start or resume (commit, versions, command, host,
iterations, wall-clock), kept in `provenance.json` and inside every checkpoint."""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path

import mujoco
import numpy as np
import torch

from motionprior import jsonio
from motionprior.nn import distributed


def _git(*args: str) -> str | None:
    root = Path(__file__).resolve().parents[3]  # the source checkout, when there is one
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True,
                             timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def _version() -> str:
    try:
        return metadata.version("motionprior")
    except metadata.PackageNotFoundError:
        return "unknown"


def cpu_model() -> str:
    """The host's processor name (Linux: /proc/cpuinfo), else platform's, else 'unknown'."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def new_segment(start_iteration: int, start_samples: int, overrides: dict | None = None,
                argv: list[str] | None = None) -> dict:
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no") if commit else None
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    return {
        "commit": commit, "dirty": None if status is None else bool(status),
        "versions": {"motionprior": _version(), "torch": str(torch.__version__),
                     "mujoco": str(mujoco.__version__), "numpy": str(np.__version__),
                     "python": platform.python_version()},
        "command": list(sys.argv if argv is None else argv),
        "host_cores": os.cpu_count(), "usable_cores": usable, "cpu": cpu_model(),
        "world_size": distributed.world_size(), "backend": distributed.backend(),
        "start_iteration": start_iteration, "start_samples": start_samples,
        "end_iteration": None, "end_samples": None,
        "started_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "ended_at": None, "wall_s": None,
        "overrides": dict(overrides or {}),
    }


def close_segment(segment: dict, iteration: int, samples: int, wall_s: float) -> dict:
    """The segment as it stands at `iteration` (called at every checkpoint and at the end)."""
    return {**segment, "end_iteration": iteration, "end_samples": samples,
            "ended_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "wall_s": round(wall_s, 3)}


def write_provenance(path: Path, segments: list[dict]) -> None:
    jsonio.write(path, {"segments": segments})

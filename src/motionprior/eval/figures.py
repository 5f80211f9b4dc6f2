"""The comparison report's figures: per-arm curves from the runs' periodic metrics."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def arm_curves(results: list[dict], key: str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per arm, the periodic `key` on the sample grid every seed reached: (samples, (S, n))."""
    out = {}
    for variant in dict.fromkeys(r["variant"] for r in results):
        series = []
        for r in (r for r in results if r["variant"] == variant):
            log = Path(r["run"]) / "metrics.jsonl"
            if log.exists():
                pts = {d["samples"]: d[key] for d in map(json.loads, log.open())
                       if d.get(key) is not None}
                series.append(pts)
        if not series:
            continue
        grid = sorted(set.intersection(*(set(s) for s in series)))
        if grid:
            out[variant] = (np.array(grid), np.array([[s[x] for x in grid] for s in series]))
    return out


def plot_bands(curves: dict, ylabel: str, path: Path) -> bool:
    """One line per arm (mean over seeds) with its min-max band; False (no file) without
    curves."""
    if not curves:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for i, (variant, (x, ys)) in enumerate(curves.items()):
        seeds = f"{len(ys)} seed" + ("s" if len(ys) > 1 else "")
        ax.plot(x, ys.mean(0), color=f"C{i}", label=f"{variant} ({seeds})")
        ax.fill_between(x, ys.min(0), ys.max(0), color=f"C{i}", alpha=0.2)
    ax.set_xlabel("samples")
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True

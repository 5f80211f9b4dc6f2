"""Learning curves of training runs (their metrics.jsonl), overlaid, as PNGs (matplotlib Agg)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml


@dataclass(frozen=True)
class Panel:
    """One plot: metrics drawn as solid, then dashed, lines per run."""

    file: str
    title: str
    ylabel: str
    keys: tuple[str, ...]
    smooth: bool  # per-iteration metrics are noisy; periodic evaluations are not smoothed
    needs: str | None = None  # "adaptive" or "task": drawn only for such runs


PANELS = (
    Panel("pose_error", "pose error (eval; dashed: DTW)", "m",
          ("eval/pose_error_m", "eval/dtw_pose_error_m"), smooth=False),
    Panel("episode_length", "episode length", "policy steps", ("episode_length",), smooth=True),
    Panel("reward_style", "style reward r_S", "mean per step", ("reward/style",), smooth=True),
    Panel("reward_task", "task reward r_G", "mean per step", ("reward/task",), smooth=True,
          needs="task"),
    Panel("alpha", "adaptive weight α", "α", ("weighting/alpha",), smooth=True,
          needs="adaptive"),
)
X_AXES = {"samples": ("samples", "environment samples"), "wall": ("wall_s", "wall clock (min)"),
          "iteration": ("iteration", "iteration")}


@dataclass
class Run:
    path: Path
    label: str
    rows: list[dict]
    config: dict

    @property
    def adaptive(self) -> bool:
        return (self.config.get("weighting") or {}).get("rule") == "adaptive"

    @property
    def has_task(self) -> bool:
        return ((self.config.get("env") or {}).get("task") or {}).get("name", "none") != "none"

    def series(self, key: str, x_key: str) -> tuple[np.ndarray, np.ndarray]:
        pts = [(r[x_key], r[key]) for r in self.rows
               if isinstance(r.get(key), (int, float)) and isinstance(r.get(x_key), (int, float))
               and math.isfinite(r[key])]
        arr = np.array(pts, dtype=np.float64).reshape(-1, 2)
        return arr[:, 0], arr[:, 1]


def read_metrics(path: Path) -> list[dict]:
    """Rows of a metrics.jsonl. A half-written last line (a run still training) is skipped;
    after a resume, rows of iterations logged past the checkpoint are superseded."""
    rows: list[dict] = []
    for line in path.read_text().splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue
        if not isinstance(row, dict):
            continue
        row = {k: math.nan if v is None else v for k, v in row.items()}  # strict JSON's null
        it = row.get("iteration")
        while isinstance(it, int) and rows and rows[-1].get("iteration", -1) >= it:
            rows.pop()
        rows.append(row)
    return rows


def load_runs(paths: list[Path]) -> list[Run]:
    runs = []
    names = [p.resolve().name for p in paths]
    for p, name in zip(paths, names, strict=True):
        metrics = p / "metrics.jsonl"
        if not metrics.is_file():
            raise FileNotFoundError(f"{p}: no metrics.jsonl (not a run folder?)")
        cfg_path = p / "config.yaml"
        config = yaml.safe_load(cfg_path.read_text()) if cfg_path.is_file() else {}
        label = name if names.count(name) == 1 else str(p)  # same folder name in two places
        runs.append(Run(p, label, read_metrics(metrics), config or {}))
    return runs


def moving_average(y: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over up to `window` points (shorter at the start), same length as y."""
    if window <= 1 or len(y) == 0:
        return y
    c = np.cumsum(np.concatenate([[0.0], y]))
    i = np.arange(1, len(y) + 1)
    lo = np.maximum(i - window, 0)
    return (c[i] - c[lo]) / (i - lo)


def _draw(ax, panel: Panel, runs: list[Run], x_key: str, x_label: str, smooth: int) -> int:
    """Draw a panel on `ax`; returns the number of lines drawn."""
    n = 0
    colors = [f"C{i % 10}" for i in range(len(runs))]
    for run, color in zip(runs, colors, strict=True):
        if (panel.needs == "adaptive" and not run.adaptive) or (
                panel.needs == "task" and not run.has_task):
            continue
        for key, style in zip(panel.keys, ("-", "--"), strict=False):
            x, y = run.series(key, x_key)
            if len(x) == 0:
                continue
            if x_key == "wall_s":
                x = x / 60.0
            y = moving_average(y, smooth) if panel.smooth else y
            marker = "o" if not panel.smooth and len(x) < 50 else None
            label = run.label if style == "-" or len(panel.keys) == 1 else None
            ax.plot(x, y, style, color=color, marker=marker, markersize=3, label=label, lw=1.4)
            n += 1
    ax.set_title(panel.title)
    ax.set_xlabel(x_label)
    ax.set_ylabel(panel.ylabel)
    ax.grid(alpha=0.3)
    if n:
        ax.legend(fontsize=8)
    return n


def plot_runs(paths: list[Path], out: Path, x: str = "samples", smooth: int = 5,
              dpi: int = 120) -> dict[str, int]:
    """One PNG per panel plus learning_curves.png (all panels) in `out`; panels with no data
    for any run are left out. Returns {file name: lines drawn}."""
    import matplotlib

    matplotlib.use("Agg")  # no display; also keeps a GUI backend from loading
    import matplotlib.pyplot as plt

    if x not in X_AXES:
        raise ValueError(f"x axis must be one of {', '.join(X_AXES)}, got {x!r}")
    x_key, x_label = X_AXES[x]
    runs = load_runs(paths)
    out.mkdir(parents=True, exist_ok=True)
    drawn: dict[str, int] = {}
    kept: list[Panel] = []
    for panel in PANELS:
        fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=dpi, layout="constrained")
        n = _draw(ax, panel, runs, x_key, x_label, smooth)
        if n:
            fig.savefig(out / f"{panel.file}.png")
            drawn[f"{panel.file}.png"] = n
            kept.append(panel)
        plt.close(fig)
    if kept:
        cols = min(len(kept), 3)
        rows = math.ceil(len(kept) / cols)
        fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 3.6 * rows), dpi=dpi,
                                 layout="constrained", squeeze=False)
        for ax, panel in zip(axes.flat, kept, strict=False):
            _draw(ax, panel, runs, x_key, x_label, smooth)
        for ax in list(axes.flat)[len(kept):]:
            ax.set_visible(False)
        fig.savefig(out / "learning_curves.png")
        plt.close(fig)
        drawn["learning_curves.png"] = sum(drawn.values())
    return drawn

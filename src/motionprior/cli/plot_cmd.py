"""`motionprior plot`: PNG learning curves of one or several runs, overlaid."""

from __future__ import annotations

import inspect
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import tyro


@dataclass(frozen=True)
class PlotArgs:
    runs: Annotated[tuple[Path, ...], tyro.conf.Positional, tyro.conf.arg(metavar="RUN_DIR")]
    """Run folders (each with metrics.jsonl and config.yaml)."""
    out: Annotated[Path | None, tyro.conf.arg(aliases=("-o",))] = None
    """Folder for the PNGs (default: RUN/plots for one run, plots/ for several)."""
    x: Literal["samples", "wall", "iteration"] = "samples"
    """Horizontal axis: environment samples, wall-clock minutes or iterations."""
    smooth: int = 5
    """Moving-average window (points) of per-iteration curves; 1 draws them raw. Periodic
    evaluations (pose error) are never smoothed."""
    dpi: int = 120
    """Resolution of the PNGs."""


def main(argv: list[str]) -> int:
    """Write learning curves (pose error, episode length, style and task reward, α for
    adaptive runs) of the given runs, overlaid, as PNGs: one per curve and learning_curves.png
    with all of them."""
    args = tyro.cli(PlotArgs, args=argv, prog="motionprior plot",
                      description=inspect.cleandoc(main.__doc__ or ""))
    from motionprior.viz.plots import PANELS, plot_runs

    if not args.runs:
        print("error: give at least one run folder", file=sys.stderr)
        return 2
    out = args.out or (args.runs[0] / "plots" if len(args.runs) == 1 else Path("plots"))
    try:
        drawn = plot_runs(list(args.runs), out, args.x, args.smooth, args.dpi)
    except (FileNotFoundError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if not drawn:
        print("error: no curve has data in these runs", file=sys.stderr)
        return 2
    for name, n in drawn.items():
        print(f"  {out / name}  ({n} lines)")
    empty = [p.file for p in PANELS if f"{p.file}.png" not in drawn]
    if empty:
        print(f"  no data (or no adaptive / task run) for: {', '.join(empty)}")
    return 0

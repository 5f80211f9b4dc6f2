"""Samples (and wall-clock) to a pose-error threshold, from runs' metrics.jsonl.

    python scripts/samples_to.py RUN_DIR [RUN_DIR ...] [--threshold 0.05]

For each run: the first periodic evaluation with DTW pose error <= threshold and fall rate 0,
its samples and wall-clock minutes, and the best periodic DTW (issue 12's measure).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def first_below(metrics: Path, threshold: float) -> tuple[dict | None, dict | None]:
    evals = [r for r in map(json.loads, metrics.read_text().splitlines())
             if "eval/dtw_pose_error_m" in r]
    hit = next((r for r in evals if r["eval/dtw_pose_error_m"] <= threshold
                and r["eval/fall_rate"] == 0), None)
    best = min(evals, key=lambda r: (r["eval/fall_rate"], r["eval/dtw_pose_error_m"]),
               default=None)
    return hit, best


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--threshold", type=float, default=0.05)
    a = p.parse_args()
    print(f"| run | samples to {a.threshold:g} m | minutes | best periodic DTW (m) | at samples |")
    print("| --- | --- | --- | --- | --- |")
    for run in a.runs:
        hit, best = first_below(run / "metrics.jsonl", a.threshold)
        cells = (f"{hit['samples']:,} | {hit['wall_s'] / 60:.1f}" if hit else "not reached | –")
        b = (f"{best['eval/dtw_pose_error_m']:.4f} | {best['samples']:,}" if best else "– | –")
        print(f"| {run} | {cells} | {b} |")


if __name__ == "__main__":
    main()

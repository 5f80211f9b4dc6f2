"""Samples (and wall-clock) to a pose-error threshold, from runs' metrics.jsonl.

    python scripts/samples_to.py [--threshold 0.05] SETTING=RUN[,RUN...] [SETTING=RUN...]

For each run: the first periodic evaluation with DTW pose error <= threshold and fall rate 0
(issue 12's measure), its samples and wall-clock minutes, and the best periodic DTW. One row
per SETTING: its clip (from the runs' config.yaml), seeds, median and range of samples-to-
threshold over the runs that reached it ("n/m reached"), median minutes, and the best DTW of
each run; with --budget, also per run the best DTW (with no falls) among evaluations within
that many samples, and where evaluations first showed no falls. A bare RUN (no '=') is its
own setting.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import yaml


def first_below(metrics: Path, threshold: float) -> tuple[dict | None, dict | None]:
    evals = [r for r in map(json.loads, metrics.read_text().splitlines())
             if "eval/dtw_pose_error_m" in r]
    hit = next((r for r in evals if r["eval/dtw_pose_error_m"] <= threshold
                and r["eval/fall_rate"] == 0), None)
    best = min(evals, key=lambda r: (r["eval/fall_rate"], r["eval/dtw_pose_error_m"]),
               default=None)
    return hit, best


def within(metrics: Path, budget: float) -> tuple[str, str]:
    """(best no-fall DTW among evaluations within `budget` samples, first no-fall samples)."""
    evals = [r for r in map(json.loads, metrics.read_text().splitlines())
             if "eval/dtw_pose_error_m" in r and r["samples"] <= budget]
    ok = [r for r in evals if r["eval/fall_rate"] == 0]
    best = f"{min(r['eval/dtw_pose_error_m'] for r in ok):.3f}" if ok else "–"
    return best, (f"{ok[0]['samples'] / 1e6:.1f}M" if ok else "–")


def row(setting: str, runs: list[Path], threshold: float, budget: float) -> str:
    cfgs = [yaml.safe_load((r / "config.yaml").read_text()) for r in runs]
    clips = sorted({Path(str(c["motion"])).stem.removeprefix("humanoid3d_") for c in cfgs})
    seeds = ",".join(str(c["seed"]) for c in cfgs)
    hits, bests, reached_at = [], [], []
    for run in runs:
        hit, best = first_below(run / "metrics.jsonl", threshold)
        last = json.loads((run / "metrics.jsonl").read_text().splitlines()[-1])
        if hit:
            hits.append((hit["samples"], hit["wall_s"] / 60))
        reached_at.append(f"{hit['samples'] / 1e6:.1f}M" if hit else
                          f">{last['samples'] / 1e6:.1f}M")
        bests.append(f"{best['eval/dtw_pose_error_m']:.3f}" if best else "–")
    if hits:
        s = [h[0] / 1e6 for h in hits]
        med = (f"{statistics.median(s):.1f}M ({min(s):.1f}–{max(s):.1f}M)"
               if len(hits) == len(runs) else f"{len(hits)}/{len(runs)} reached")
        minutes = f"{statistics.median(h[1] for h in hits):.0f}"
    else:
        med, minutes = f"0/{len(runs)} reached", "–"
    cells = (f"| {setting} | {', '.join(clips)} | {seeds} | {med} | {' / '.join(reached_at)} | "
             f"{minutes} | {' / '.join(bests)} |")
    if budget:
        w = [within(r / "metrics.jsonl", budget) for r in runs]
        cells += f" {' / '.join(b for b, _ in w)} | {' / '.join(f for _, f in w)} |"
    return cells


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("settings", nargs="+")
    p.add_argument("--threshold", type=float, default=0.05)
    p.add_argument("--budget", type=float, default=0.0)
    a = p.parse_args()
    extra = (f" best no-fall DTW within {a.budget / 1e6:g}M (m) | first no-fall evaluation |"
             if a.budget else "")
    print(f"| setting | clip | seeds | samples to {a.threshold:g} m: median (range) | per seed "
          f"| minutes (median) | best periodic DTW per seed (m) |" + extra)
    print("| --- | --- | --- | --- | --- | --- | --- |" + (" --- | --- |" if a.budget else ""))
    for item in a.settings:
        label, sep, runs = item.partition("=")
        paths = [Path(r) for r in (runs if sep else label).split(",")]
        print(row(label if sep else str(paths[0]), paths, a.threshold, a.budget))


if __name__ == "__main__":
    main()

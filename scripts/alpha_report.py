"""Adaptive-weighting trajectories of runs: alpha, its target and the relative losses.

    python scripts/alpha_report.py RUN [RUN ...] --out DIR

Writes DIR/alpha.png (alpha, alpha*, L_G, L_S against samples; dashed lines at the runs'
resume segments, where perturbations were switched on) and prints a markdown table per run:
share of iterations with alpha inside the bounds (0.1, 0.9) by more than 0.01, alpha's
quantiles, and the mean alpha, L_G, L_S and rewards of every provenance segment (with that
segment's overrides).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def load(run: Path) -> tuple[list[dict], list[dict]]:
    rows = [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines() if x]
    segments = json.loads((run / "provenance.json").read_text())["segments"]
    return rows, segments


def table(run: Path, rows: list[dict], segments: list[dict], lo: float, hi: float) -> str:
    a = np.array([r["weighting/alpha"] for r in rows])
    inside = float(np.mean((a > lo + 0.01) & (a < hi - 0.01)))
    q = np.quantile(a, [0.05, 0.5, 0.95])
    out = [f"**{run}**: {len(a)} iterations, alpha inside ({lo:g}, {hi:g}) for "
           f"{100 * inside:.0f} %, quantiles 5/50/95 % = {q[0]:.3f} / {q[1]:.3f} / {q[2]:.3f}",
           "", "| segment (iterations) | overrides | mean alpha | alpha at end | mean L_G | "
           "mean L_S | mean r_G | mean r_S |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for s in segments:
        seg = [r for r in rows if s["start_iteration"] < r["iteration"] <= s["end_iteration"]]
        if not seg:
            continue
        over = ", ".join(f"{k}={v}" for k, v in (s.get("overrides") or {}).items()) or "–"

        def m(k: str, seg: list[dict] = seg) -> float:
            return float(np.mean([r[k] for r in seg]))

        out.append(f"| {s['start_iteration']}–{s['end_iteration']} | {over} | "
                   f"{m('weighting/alpha'):.3f} | {seg[-1]['weighting/alpha']:.3f} | "
                   f"{m('weighting/L_G'):.3f} | {m('weighting/L_S'):.3f} | "
                   f"{m('reward/task'):.3f} | {m('reward/style'):.3f} |")
    return "\n".join(out)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--alpha-min", type=float, default=0.1)
    p.add_argument("--alpha-max", type=float, default=0.9)
    a = p.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a.out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(len(a.runs), 2, figsize=(12, 3.2 * len(a.runs)), squeeze=False)
    for (ax_a, ax_l), run in zip(axes, a.runs, strict=True):
        rows, segments = load(run)
        x = np.array([r["samples"] for r in rows]) / 1e6
        ax_a.plot(x, [r["weighting/alpha"] for r in rows], label="α")
        if "weighting/alpha_target" in rows[-1]:
            ax_a.plot(x, [r["weighting/alpha_target"] for r in rows], lw=0.6, alpha=0.6,
                      label="α* (target)")
        ax_a.axhline(a.alpha_min, color="k", lw=0.5)
        ax_a.axhline(a.alpha_max, color="k", lw=0.5)
        ax_a.set_ylim(0, 1)
        ax_l.plot(x, [r["weighting/L_G"] for r in rows], label="L_G (task)")
        ax_l.plot(x, [r["weighting/L_S"] for r in rows], label="L_S (style)")
        ax_l.axhline(1.0, color="k", lw=0.5)
        for ax in (ax_a, ax_l):
            for s in segments[1:]:
                ax.axvline(s["start_samples"] / 1e6, color="r", ls="--", lw=0.8)
            ax.set_xlabel("samples (M)")
            ax.legend(fontsize=8)
        ax_a.set_title(f"{run.name}: α", fontsize=9)
        ax_l.set_title(f"{run.name}: relative losses", fontsize=9)
        print(table(run, rows, segments, a.alpha_min, a.alpha_max))
        print()
    fig.tight_layout()
    fig.savefig(a.out / "alpha.png", dpi=110)


if __name__ == "__main__":
    main()

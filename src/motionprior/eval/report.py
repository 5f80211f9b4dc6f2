"""Comparison report: table with 95% intervals over seeds, learning curves, results.json."""

from __future__ import annotations

import json
import math
from pathlib import Path

from motionprior.eval.stats import mean_ci95, permutation_p

METRICS = (("dtw_pose_error_m", "DTW pose error (m)"), ("pose_error_m", "time-aligned (m)"),
           ("fall_rate", "fall rate"), ("task_reward", "task reward"))
RATES = {"fall_rate"}  # bounded in [0, 1]: their intervals are clipped to it
NO_WALK = 0.5
"""An arm whose mean fall rate is at least this did not learn to walk at the budget."""


def _fmt(mean: float, half: float, rate: bool = False) -> str:
    if not math.isfinite(mean):
        return "–"
    if not math.isfinite(half):
        return f"{mean:.3f}"
    if rate:
        lo, hi = max(0.0, mean - half), min(1.0, mean + half)
        return f"{mean:.3f} [{lo:.3f}, {hi:.3f}]"
    return f"{mean:.3f} ± {half:.3f}"


def walks(entry: dict) -> bool:
    return "fall_rate" not in entry or entry["fall_rate"]["mean_ci95"][0] < NO_WALK


def summarise(results: list[dict]) -> dict[str, dict]:
    out: dict[str, dict] = {}
    for variant in dict.fromkeys(r["variant"] for r in results):
        rows = [r for r in results if r["variant"] == variant]
        entry: dict = {"seeds": len(rows),
                       "samples": [r.get("samples") for r in rows],
                       "wall_clock_s": [r.get("wall_clock_s") for r in rows]}
        for key, _ in METRICS:
            vals = [float(r[key]) for r in rows if key in r]
            if vals:
                entry[key] = {"values": vals, "mean_ci95": mean_ci95(vals)}
        out[variant] = entry
    base = out.get("amp", {}).get("dtw_pose_error_m")
    for variant, entry in out.items():
        if variant != "amp" and base and "dtw_pose_error_m" in entry:
            entry["p_vs_amp"] = permutation_p(entry["dtw_pose_error_m"]["values"],
                                              base["values"])
    return out


def _verdict(variant: str, entry: dict, base: dict | None) -> str:
    flag = "" if walks(entry) else "**did not learn to walk at this budget** (fall rate ≥ 0.5); "
    if variant == "amp" or base is None or "p_vs_amp" not in entry:
        return flag.rstrip("; ")
    m, bm = entry["dtw_pose_error_m"]["mean_ci95"][0], base["mean_ci95"][0]
    better = "lower" if m < bm else "higher"
    sig = "significant" if entry["p_vs_amp"] < 0.05 else "within noise"
    return f"{flag}{better} than amp, {sig} (p = {entry['p_vs_amp']:.2f})"


def _plot(results: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    colours: dict[str, str] = {}
    for r in results:
        log = Path(r["run"]) / "metrics.jsonl"
        if not log.exists():
            continue
        pts = [(d["samples"], d["eval/dtw_pose_error_m"]) for d in map(json.loads, log.open())
               if "eval/dtw_pose_error_m" in d]
        if not pts:
            continue
        xs, ys = zip(*pts, strict=True)
        colour = colours.setdefault(r["variant"], f"C{len(colours)}")
        label = r["variant"] if r["seed"] == 0 else None
        ax.plot(xs, ys, color=colour, alpha=0.8, label=label)
    ax.set_xlabel("samples")
    ax.set_ylabel("DTW pose error (m), periodic eval")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_report(args, results: list[dict]) -> None:
    out: Path = args.out
    summary = summarise(results)
    (out / "results.json").write_text(json.dumps({"runs": results, "summary": summary},
                                                 indent=2, default=str))
    _plot(results, out / "learning_curves.png")
    base = summary.get("amp", {}).get("dtw_pose_error_m")
    lines = [f"# Comparison: {args.variants} (task {args.task}, motion {args.motion}"
             f"{', dataset ' + args.dataset if args.dataset else ''})", "",
             f"Budget per run: {args.budget}; {args.seeds} seed(s); evaluation: "
             f"{args.episodes} episodes, {args.seconds:g} s cap, deterministic policy.", "",
             "| variant | seeds | " + " | ".join(n for _, n in METRICS)
             + " | samples / run | wall-clock / run (min) | vs amp |",
             "|" + " --- |" * (len(METRICS) + 5)]
    for variant, e in summary.items():
        cells = [_fmt(*e[k]["mean_ci95"], rate=k in RATES) if k in e else "–"
                 for k, _ in METRICS]
        samples = [s for s in e["samples"] if s is not None]
        walls = [w / 60 for w in e["wall_clock_s"] if w is not None and math.isfinite(w)]
        lines.append(f"| {variant} | {e['seeds']} | " + " | ".join(cells)
                     + f" | {int(sum(samples) / max(len(samples), 1)):,} | "
                     + (f"{sum(walls) / len(walls):.1f}" if walls else "–")
                     + f" | {_verdict(variant, e, base)} |")
    lines += ["", "Values are mean ± half-width of the 95% Student-t interval over seeds; for "
              "the fall rate, mean [interval clipped to 0-1]. Pose errors of an arm that did "
              "not learn to walk are errors of short episodes that end in falls. "
              "'vs amp' uses an exact two-sided permutation test on the per-seed DTW pose "
              "errors; with 2-3 seeds per arm the smallest reachable p is 0.1-0.33, so no "
              "difference can be significant at 0.05 and such differences are reported as "
              "within noise.", "", "![learning curves](learning_curves.png)", ""]
    (out / "report.md").write_text("\n".join(lines))

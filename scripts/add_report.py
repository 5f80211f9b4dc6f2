"""results/add/README.md and its figures, from committed artifacts only.

    python scripts/add_report.py [--check]

The ADD run (`walk-add`, results/add/runs/), the tracking baseline's runs at the same budget
and world count (results/compare/heading-10m's tracking arm) and the AMP walks of the
efficiency study, for their learning curves; the final evaluations (32 x 20 s, evaluation
seed 1234, evaluator 2) of each run's last policy; and the weight ADD's discriminator puts
on each feature group over training (`add/weight/<group>` in metrics.jsonl). `--check` exits 1
if the committed README differs from what the artifacts give (the figures are redrawn only
without it).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from efficiency_report import evaluations, first, spread

OUT = Path("results/add")
ADD = OUT / "runs/walk-add-s0"
TRACKING = [Path(f"results/compare/heading-10m/runs/tracking-s{s}") for s in range(3)]
AMP = [Path(f"results/efficiency/runs/rsi1-std01-s{s}") for s in range(3)]
DTW = "dtw_pose_error_m"  # world axes, against the training clip
HEADING = "dtw_local_pose_error_m"  # the same in the heading frame: the study's yardstick
REFS = {"protomotions walk": "dtw_local_pose_error_m/protomotions/amp_humanoid_walk",
        "long walk (unseen)": "dtw_local_pose_error_m/motions/humanoid3d_long_walk3"}
MARGIN = 0.01  # the "within 0.01 m of the tracking baseline"


def _f(x: float | None, digits: int = 4) -> str:
    return "–" if x is None else f"{x:.{digits}f}"


def _m(samples: int | None, end: int) -> str:
    return f"{samples / 1e6:.1f}M" if samples is not None else f">{end / 1e6:.1f}M"


def segments(run: Path) -> list[dict]:
    return json.loads((run / "provenance.json").read_text())["segments"]


def curve_row(label: str, run: Path, evaluator: int) -> list[str]:
    evals = evaluations(run)
    end = evals[-1]["samples"] if evals else 0
    no_fall = [r["eval/" + HEADING] for r in evals if r["eval/fall_rate"] == 0]
    last = [r["eval/" + HEADING] for r in evals[-10:]]
    seg = segments(run)
    return [label, run.name, seg[0]["commit"][:7], str(evaluator), f"{end / 1e6:.1f}M",
            f"{sum(s['wall_s'] for s in seg) / 60:.0f}",
            _m(first(evals, lambda d, f: f == 0), end),
            _m(first(evals, lambda d, f: d <= 0.03 and f == 0, key=HEADING), end),
            _f(min(no_fall) if no_fall else None, 3), _f(float(np.mean(last)), 3),
            _f(spread(evals, key=HEADING), 3)]


def final(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.exists() else None


def weights(run: Path) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Group names, the iterations' samples and their (iterations, groups) weights."""
    rows = [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines()]
    keys = [k for k in rows[0] if k.startswith("add/weight/")]
    rows = [r for r in rows if keys[0] in r]
    return ([k.removeprefix("add/weight/") for k in keys],
            np.array([r["samples"] for r in rows]),
            np.array([[r[k] for k in keys] for r in rows]))


def figures(curves: list[tuple[str, Path, int]], names: list[str], samples: np.ndarray,
            w: np.ndarray) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for (label, run, _), colour in zip(curves, plt.cm.tab10.colors, strict=False):
        evals = evaluations(run)
        x = [r["samples"] / 1e6 for r in evals]
        axes[0].plot(x, [r["eval/" + HEADING] for r in evals], color=colour, lw=1,
                     label=f"{label} {run.name}")
        axes[1].plot(x, [r["eval/fall_rate"] for r in evals], color=colour, lw=1)
    axes[0].set(title="periodic DTW pose error vs the walk (heading frame)",
                xlabel="samples (M)", ylabel="m", ylim=(0, 0.2))
    axes[1].set(title="periodic fall rate", xlabel="samples (M)", ylabel="share of episodes")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(OUT / "curves.png", dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    tail = samples >= samples[-1] * 0.9
    axes[0].barh(names, w[tail].mean(0))
    axes[0].invert_yaxis()
    axes[0].set(title="ADD: mean |dD/dz| per group, last 10 % of training",
                xlabel="per normalised dimension")
    for i, name in enumerate(names):
        axes[1].plot(samples / 1e6, w[:, i], lw=1, label=name)
    axes[1].set(title="over training", xlabel="samples (M)", ylabel="mean |dD/dz|")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(OUT / "weights.png", dpi=110)
    plt.close(fig)


def report() -> tuple[str, str, list[tuple[str, Path, int]], tuple]:
    """README.md's text, summary.md's (the final table and the verdict, for the project
    README), the curves' runs and the weights."""
    # (arm, run, the evaluator of its periodic evaluations: the tracking runs trained before
    # issue 29)
    curves = ([("add", ADD, 2)] + [("tracking", r, 1) for r in TRACKING]
              + [("amp", r, 2) for r in AMP if (r / "metrics.jsonl").exists()])
    head = ["arm", "run", "commit", "evaluator", "samples", "minutes", "first no-fall evaluation",
            "first ≤ 0.03 m, no falls", "best no-fall DTW (m)", "mean of last 10 (m)",
            "last-10 spread (m)"]
    lines = ["# ADD on the walk (issue 32)", "",
             "Generated by `python scripts/add_report.py` from committed artifacts.", "",
             "ADD (`--preset walk-add`) against the tracking baseline at the same budget "
             "(10M samples) and worlds (512): the tracking arm of "
             "`results/compare/heading-10m` (its runs have no task). Periodic evaluations: "
             "8 episodes x 10 s, DTW against the training clip in the heading frame (the "
             "calibrated yardstick; world axes in the final table). The tracking "
             "runs' periodic evaluations predate the calibrated evaluator (evaluator 1: "
             "against their own clip it warped the same-time reference, without a phase "
             "artifact); every final evaluation is evaluator 2. The AMP curves are the "
             "efficiency study's pure-style walks (5M samples, rsi 1, std 0.1, EMA 0.98). "
             "ADD has one seed here: how it ranks against tracking is one draw; "
             "`motionprior compare --variants tracking,add` over seeds would test it.", "",
             "```bash",
             "motionprior train --preset walk-add --seed 0 --max-samples 10000000 "
             "--env.num-envs 512 --eval-every 25 --out results/add/runs/walk-add-s0",
             "motionprior eval results/add/runs/walk-add-s0/last.pt --reference "
             "../shared/data/protomotions/amp_humanoid_walk.npy "
             "../shared/data/deepmimic/motions/humanoid3d_long_walk3.txt "
             "--out results/add/runs/walk-add-s0/eval_last.json   # and the run folder "
             "(best.pt) --out .../eval_best.json",
             "python scripts/add_report.py", "```", "",
             "## Learning", "", "| " + " | ".join(head) + " |",
             "| " + " | ".join("---" for _ in head) + " |"]
    lines += ["| " + " | ".join(curve_row(*c)) + " |" for c in curves]
    lines += ["", "![learning curves](curves.png)", "",
              "## Final evaluation (last policy, 32 x 20 s, seed 1234, evaluator 2)", ""]
    start = len(lines)
    lines += ["| arm | run | fall rate | DTW vs the walk, world axes (m) | heading frame (m) | "
              + " | ".join(f"{k} (m)" for k in REFS) + " |",
              "| --- | --- | --- | --- | --- | " + " | ".join("---" for _ in REFS) + " |"]
    finals = [("add", ADD, final(ADD / "eval_last.json"))] + [
        ("tracking", r, final(r / "eval.json")) for r in TRACKING]
    best = final(ADD / "eval_best.json")  # best.pt, chosen by the periodic evaluations
    for arm, run, e in finals:
        if e is None:
            lines.append(f"| {arm} | {run.name} | not evaluated yet | | | "
                         + " | ".join("" for _ in REFS) + " |")
            continue
        lines.append(f"| {arm} | {run.name} | {e['fall_rate']:.3f} | {_f(e[DTW])} | "
                     f"{_f(e['dtw_local_pose_error_m'])} | "
                     + " | ".join(_f(e.get(k)) for k in REFS.values()) + " |")
    if best is not None:
        lines.append(f"| add, best.pt ({best['samples'] / 1e6:.1f}M) | {ADD.name} | "
                     f"{best['fall_rate']:.3f} | {_f(best[DTW])} | "
                     f"{_f(best['dtw_local_pose_error_m'])} | "
                     + " | ".join(_f(best.get(k)) for k in REFS.values()) + " |")
    add, tracks = finals[0][2], [e for _, _, e in finals[1:] if e is not None]
    if add is not None and tracks:
        gaps = {k: add[k] - float(np.mean([e[k] for e in tracks])) for k in (HEADING, DTW)}
        met = all(g <= MARGIN for g in gaps.values()) and add["fall_rate"] == 0
        lines += ["", f"ADD's last policy minus the tracking seeds' mean: "
                  f"{gaps[HEADING]:+.4f} m in the heading frame, {gaps[DTW]:+.4f} m in world "
                  f"axes; fall rate {add['fall_rate']:.3f}. The target (within {MARGIN} m, "
                  f"no falls): {'met' if met else 'missed'}."]
    summary = "\n".join(lines[start:]) + "\n"
    names, samples, w = weights(ADD)
    tail, head10 = samples >= samples[-1] * 0.9, samples <= samples[-1] * 0.1
    order = np.argsort(-w[tail].mean(0))
    lines += ["", "## The weights ADD's discriminator puts on each feature group", "",
              "Mean over the group's dimensions and the rollout's samples of |∂D/∂z|, z the "
              "difference from the reference divided by its running mean |Δ| (so the groups "
              "compare in units of their typical error), logged every iteration.", "",
              "| group | first 10 % of training | last 10 % | share, last 10 % |",
              "| --- | --- | --- | --- |"]
    total = w[tail].mean(0).sum()
    for i in order:
        lines.append(f"| {names[i]} | {w[head10, i].mean():.4f} | {w[tail, i].mean():.4f} | "
                     f"{w[tail, i].mean() / total:.2f} |")
    lines += ["", "![feature-group weights](weights.png)", ""]
    return "\n".join(lines), summary, curves, (names, samples, w)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--check", action="store_true")
    args = parser.parse_args()
    text, summary, curves, (names, samples, w) = report()
    files = {OUT / "README.md": text, OUT / "summary.md": summary}
    if args.check:
        stale = [str(f) for f, t in files.items() if not f.exists() or f.read_text() != t]
        if stale:
            print(f"{', '.join(stale)} stale: run python scripts/add_report.py",
                  file=sys.stderr)
            return 1
        return 0
    for f, t in files.items():
        f.write_text(t)
    figures(curves, names, samples, w)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""results/efficiency/README.md's tables, from committed artifacts only.

    python scripts/efficiency_report.py [--plan results/efficiency/plan.yaml] [--check]

The plan names, for each setting, its runs (folders with config.yaml, metrics.jsonl and
provenance.json) and the target it is held to; and the bench files (`bench train --json-out`,
`bench physics --json-out`) measured before and after. Per run: the first periodic evaluation
meeting the target (samples), the first with no falls, the best DTW with no falls within the
budget, and the spread (max - min) of the last 10 periodic evaluations' DTW, of the deployed
policy and, where the run averaged its weights, of the trained weights. `--check` exits 1 if
the README differs from what the plan generates.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import yaml

from motionprior.cli.bench_bound import ratio_if

WORLD = "dtw_pose_error_m"  # world axes, against the training clip (samples-to-0.05's)
HEADING = "dtw_local_pose_error_m"  # the same in the heading frame: the study's measure
LAST = 10


def evaluations(run: Path, prefix: str = "eval/") -> list[dict]:
    rows = [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines()]
    return [r for r in rows if prefix + WORLD in r]


def first(evals: list[dict], ok, prefix: str = "eval/", key: str = WORLD) -> int | None:
    hit = next((r for r in evals if ok(r[prefix + key], r[prefix + "fall_rate"])), None)
    return hit["samples"] if hit else None


def spread(evals: list[dict], prefix: str = "eval/", key: str = WORLD) -> float | None:
    if len(evals) < LAST or any(prefix + key not in r for r in evals[-LAST:]):
        return None
    last = [r[prefix + key] for r in evals[-LAST:]]
    return max(last) - min(last)


def _m(samples: int | None, end: int) -> str:
    return f"{samples / 1e6:.1f}M" if samples is not None else f">{end / 1e6:.1f}M"


def _f(x: float | None, digits: int = 3) -> str:
    return "–" if x is None else f"{x:.{digits}f}"


def run_row(setting: dict, run: Path) -> list[str]:
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    evals = evaluations(run)
    end = evals[-1]["samples"] if evals else 0
    budget = float(setting["budget"])
    target = setting["target"]
    # the old-default runs (evaluator 1) logged world axes only; every other run here is
    # evaluator 2 (its plan entry says which)
    scored = all("eval/" + HEADING in r for r in evals)
    key = HEADING if scored else WORLD

    def meets(k: str) -> int | None:
        if target == "dtw":
            return first(evals, lambda d, f: d <= setting["threshold"] and f == 0, key=k)
        return first(evals, lambda d, f: f <= setting["threshold"], key=k)  # falls

    meet = meets(HEADING) if scored else None
    world = meets(WORLD)
    within = [r["eval/" + key] for r in evals
              if r["samples"] <= budget and r["eval/fall_rate"] == 0]
    trained = evaluations(run, "eval_trained/")
    prov = json.loads((run / "provenance.json").read_text())["segments"]
    minutes = sum(s["wall_s"] for s in prov) / 60
    met = meet is not None and meet <= budget
    return [setting["name"], Path(str(cfg["motion"])).stem.removeprefix("humanoid3d_"),
            str(cfg["seed"]), (_m(meet, end) + (" ✓" if met else "")) if scored else "–",
            _m(world, end) + (" ✓" if world is not None and world <= budget else ""),
            _m(first(evals, lambda d, f: f == 0), end),
            _f(min(within) if within else None) + ("" if scored else " (world)"),
            _f(spread(evals, key=HEADING)), _f(spread(evals)),
            _f(spread(trained, "eval_trained/", HEADING)), f"{end / 1e6:.1f}M",
            f"{minutes:.0f}", prov[0]["commit"][:7]]


def _target(s: dict) -> str:
    t = s["threshold"]
    return f"DTW ≤ {t:g} m with no falls" if s["target"] == "dtw" else f"fall rate ≤ {t:g}"


def bench_rows(plan: dict, root: Path) -> list[str]:
    out = ["| measurement | setting | training samples/s | physics-only samples/s | ratio "
           "(median of the iterations' where measured so) | PPO update: matmul GFLOP/s "
           "achieved / a 2048² matmul's | ratio with the update at the matmul's rate | ratio with "
           "no update at all | machine |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for b in plan.get("bench", []):
        r = json.loads((root / b["file"]).read_text())
        out.append(f"| {b['what']} | {b['label']} | {r.get('training_sps', float('nan')):,.0f}"
                   f" | {r['physics_sps']:,.0f} | "
                   f"{_f(r.get('ratio', r['training_sps'] / r['physics_sps']), 2)} | "
                   + (f"{r['update_flops'] / 1e9:.0f} / {r['matmul_flops'] / 1e9:.0f} | "
                      f"{r['ratio_at_matmul_rate']:.2f}" if "update_flops" in r else "– | –")
                   + " | " + (f"{ratio_if(r['ratio'], r['stages_s'], 0.0):.2f}"
                              if "stages_s" in r and "ratio" in r else "–")
                   + f" | {r.get('cpu', 'not recorded (bench files before 2026-12-23)')} |")
    return out


def profile_rows(plan: dict, root: Path) -> list[str]:
    """Stage shares of an iteration, one column per profiled bench file."""
    files = [b for b in plan.get("bench", []) if "profile" in b]
    if not files:
        return []
    data = [json.loads((root / b["file"]).read_text()) for b in files]
    out = ["| stage | " + " | ".join(f"{b['profile']}: ms/iteration (share)" for b in files)
           + " |", "|" + " --- |" * (len(files) + 1)]
    shares = []
    for d in data:
        rows = dict(d["stages_s"])
        if d.get("eval_every") and d.get("evaluation_s"):
            rows["evaluation"] = d["evaluation_s"] / d["eval_every"]
        shares.append(rows)
    from motionprior.train.trainer import STAGES  # the bench's stages, as it times them

    names = {**STAGES, "evaluation": "periodic evaluation (spread over its iterations)"}
    for key, name in names.items():
        cells = [f"{1000 * r[key]:.0f} ({r[key] / sum(r.values()):.0%})" if key in r else "–"
                 for r in shares]
        out.append(f"| {name} | " + " | ".join(cells) + " |")
    return out


def physics_rows(plan: dict, root: Path) -> list[str]:
    if not plan.get("physics"):
        return []
    d = json.loads((root / plan["physics"]).read_text())
    clips = list(d["settings"][0]["playback"])
    out = ["| solver setting | physics-only samples/s | vs today | " + " | ".join(
        f"{c}: mean body difference (mm) / foot contacts differing" for c in clips)
        + " | equivalent |", "|" + " --- |" * (4 + len(clips))]
    for r in d["settings"]:
        cells = [f"{1000 * r['playback'][c]['mean_body_m']:.3f} / "
                 f"{r['playback'][c]['contact_mismatch']:.2%}" for c in clips]
        out.append(f"| {r['setting']} | {r['physics_sps']:,.0f} | {r['vs_today']:.2f} | "
                   + " | ".join(cells) + f" | {'yes' if r['equivalent'] else 'no'} |")
    return out


def report(plan: dict, root: Path) -> str:
    head = ["setting", "clip", "seed", "samples to target (heading frame)",
            "samples to it, world axes", "first no-fall evaluation",
            "best no-fall DTW within budget (m)", f"last-{LAST} spread (m)",
            f"last-{LAST} spread, world axes (m)",
            f"last-{LAST} spread, trained weights (m)", "samples run", "minutes", "commit"]
    lines = [plan["title"], "", plan["intro"].strip(), "",
             "| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    cpus = set()
    for setting in plan["settings"]:
        for run in setting["runs"]:
            if not (root / run / "policy.pt").exists() and not setting.get("stopped"):
                # planned, or still running
                lines.append(f"| {setting['name']} | `{Path(run).name}`: not finished |"
                             + " |" * (len(head) - 2))
                continue
            lines.append("| " + " | ".join(run_row(setting, root / run)) + " |")
            for s in json.loads((root / run / "provenance.json").read_text())["segments"]:
                if s.get("cpu"):  # recorded since issue 15
                    cpus.add(f"{s['cpu']} ({s.get('usable_cores')} cores)")
    lines += ["", "Targets: " + "; ".join(
        f"{s['name']}: {_target(s)} by {float(s['budget']) / 1e6:g}M samples"
        for s in plan["settings"]) + ".", ""]
    if plan.get("bench"):
        lines += bench_rows(plan, root) + [""] + profile_rows(plan, root) + [""]
    if plan.get("physics"):
        lines += physics_rows(plan, root) + [""]
    lines += [f"Machine of every run: {', '.join(sorted(cpus))}.", "",
              "Settings:", ""] + [f"- **{s['name']}**: {s['what'].strip()}"
                                  for s in plan["settings"]]
    if plan.get("notes"):
        lines += ["", plan["notes"].strip()]
    lines += ["", "Regenerate: `python scripts/efficiency_report.py` (from the repository root)."]
    return "\n".join(lines) + "\n"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--plan", type=Path, default=Path("results/efficiency/plan.yaml"))
    p.add_argument("--check", action="store_true")
    a = p.parse_args()
    plan = yaml.safe_load(a.plan.read_text())
    text = report(plan, Path("."))
    out = a.plan.parent / "README.md"
    if a.check:
        return 0 if out.exists() and out.read_text() == text else 1
    out.write_text(text)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

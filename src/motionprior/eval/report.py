"""Comparison report: per-arm means with 95% intervals, each arm against `amp` (difference
with its interval, exact permutation p, Hedges' g), samples to 0.05 m, learning curves over
seeds and alpha of the adaptive arms; every number from the runs' committed artifacts."""

from __future__ import annotations

import json
import math
import statistics
from pathlib import Path

from motionprior.eval.figures import arm_curves, plot_bands
from motionprior.eval.stats import hedges_g, mean_ci95, permutation_p, welch_diff_ci95
from motionprior.motion.io import reference_name

LABELS = {"dtw_local_pose_error_m": "DTW vs training clip (m)",
          "dtw_pose_error_m": "DTW vs training clip, world axes (m)",
          "local_pose_error_m": "time-aligned (m)",
          "pose_error_m": "time-aligned, world axes (m)", "fall_rate": "fall rate",
          "task_reward": "task reward", "heading_speed_error_mps": "speed error (m/s)",
          "heading_direction_error_rad": "direction error (rad)"}
RATES = {"fall_rate"}  # bounded in [0, 1]: their intervals are clipped to it
NO_WALK = 0.5
"""An arm whose mean fall rate is at least this did not learn to walk at the budget."""
THRESHOLD_M = 0.05
REACH = (("walk", math.inf), ("0.10", 0.10), ("0.05", THRESHOLD_M))
"""Milestones of the periodic evaluations: the first without falls, then DTW thresholds."""


PERIODIC = "eval/dtw_local_pose_error_m"
"""The periodic evaluations' DTW (heading frame, against the training clip)."""


def primary_key(references: tuple[str, ...]) -> str:
    """DTW in the heading frame against the first extra reference (the study's walk), else the
    training clip. Heading frame: arms on the heading task turn on command, and the AMP
    formula's world axes would score the direction they face."""
    return f"dtw_local_pose_error_m/{reference_name(references[0])}" if references \
        else "dtw_local_pose_error_m"


def _label(key: str) -> str:
    if key in LABELS:
        return LABELS[key]
    frame = "" if key.startswith("dtw_local_") else ", world axes"
    return f"DTW vs {key.split('/', 1)[-1]}{frame} (m)"


def metric_keys(results: list[dict], primary: str, training: str = ""
                ) -> list[tuple[str, str]]:
    """The reported metrics, primary first; a reference named like the training clip
    (`training`) is left out: "DTW vs training clip" already measures it."""
    present = {k for r in results for k in r}
    refs = sorted(k for k in present if k.startswith("dtw_local_pose_error_m/")
                  and k != f"dtw_local_pose_error_m/{training}")
    dtw = [primary] + [k for k in ("dtw_local_pose_error_m", *refs) if k != primary]
    keys = dtw + [k for k in ("local_pose_error_m", "fall_rate", "task_reward",
                              "heading_speed_error_mps", "heading_direction_error_rad",
                              *(k.replace("_local", "") for k in dtw), "pose_error_m")
                  if k in present]
    return [(k, _label(k)) for k in keys]


def world_axes(key: str) -> bool:
    """A pose error in the AMP formula's world axes (not the heading frame)."""
    return "pose_error_m" in key and "local" not in key


def samples_to(run: Path, threshold: float = THRESHOLD_M) -> int | None:
    """Samples at the first periodic evaluation with DTW <= threshold and no falls
    (threshold inf: the first without falls)."""
    log = run / "metrics.jsonl"
    if not log.exists():
        return None
    for d in map(json.loads, log.read_text().splitlines()):
        if d.get(PERIODIC, math.nan) <= threshold and d.get("eval/fall_rate") == 0:
            return int(d["samples"])
    return None


def _fmt(mean: float, half: float, rate: bool = False) -> str:
    if not math.isfinite(mean):
        return "–"
    if not math.isfinite(half):
        return f"{mean:.3f}"
    if rate:
        return f"{mean:.3f} [{max(0.0, mean - half):.3f}, {min(1.0, mean + half):.3f}]"
    return f"{mean:.3f} ± {half:.3f}"


def walks(entry: dict) -> bool:
    return "fall_rate" not in entry or entry["fall_rate"]["mean_ci95"][0] < NO_WALK


def summarise(results: list[dict], primary: str = "dtw_local_pose_error_m",
              training: str = "") -> dict[str, dict]:
    keys = [k for k, _ in metric_keys(results, primary, training)]
    out: dict[str, dict] = {}
    for variant in dict.fromkeys(r["variant"] for r in results):
        rows = [r for r in results if r["variant"] == variant]
        entry: dict = {"seeds": len(rows), "samples": [r.get("samples") for r in rows],
                       "wall_clock_s": [r.get("wall_clock_s") for r in rows],
                       **{f"samples_to_{name}": [samples_to(Path(r["run"]), t) for r in rows]
                          for name, t in REACH}}
        for key in keys:
            vals = [float(r[key]) for r in rows if key in r]
            if vals:
                entry[key] = {"values": vals, "mean_ci95": mean_ci95(vals)}
        out[variant] = entry
    base = out.get("amp", {}).get(primary)
    for variant, entry in out.items():
        if variant != "amp" and base and primary in entry:
            a, b = entry[primary]["values"], base["values"]
            entry["vs_amp"] = {"diff_ci95": welch_diff_ci95(a, b), "p": permutation_p(a, b),
                               "hedges_g": hedges_g(a, b), "separated": separated(a, b),
                               "seeds": [len(a), len(b)]}
    return out


FLOOR_SEEDS = 3
"""Seeds a side at which complete separation stands in for p < 0.05: there the exact
permutation p cannot go below 0.1 (2 of 20 relabellings), so p < 0.05 alone would make
every 3-seed difference unresolvable by construction."""


def is_real(v: dict) -> bool:
    """A difference against amp that this budget and these seeds resolve: a 95% Welch
    interval that excludes 0, and the exact permutation p below 0.05 or, with at least
    FLOOR_SEEDS a side, at its floor (every seed of the arm on one side of every amp seed)."""
    diff, half = v["diff_ci95"]
    floor = v["separated"] and min(v["seeds"]) >= FLOOR_SEEDS
    return math.isfinite(half) and abs(diff) > half and (v["p"] < 0.05 or floor)


CHANGES = ("adaptive", "hierarchical", "adaptive-hierarchical", "normadv")
"""The arms that change AMP itself (amp-data changes its data, tracking is the baseline)."""


def _difference(v: dict) -> tuple[str, str]:
    """('0.0200 m lower', '95% CI -0.0223 to -0.0177 m') of a comparison with amp; the
    interval is '' when it is undefined."""
    diff, half = v["diff_ci95"]
    ci = f"95% CI {diff - half:+.4f} to {diff + half:+.4f} m" if math.isfinite(half) else ""
    return f"{abs(diff):.4f} m {'lower' if diff < 0 else 'higher'}", ci


def _against(variant: str, entry: dict) -> str:
    size, ci = _difference(entry["vs_amp"])
    return f"{variant} ({size}" + (f", {ci}" if ci else "") + f", p = {entry['vs_amp']['p']:.3f})"


def answer(summary: dict[str, dict], primary: str, label: str, budget: str,
           remaining: int = 0, playback: dict | None = None) -> str:
    """The answer paragraph, composed from the summary only (no typed numbers); '' without
    an amp arm."""
    amp = summary.get("amp")
    if not amp or primary not in amp:
        return ""
    m, h = amp[primary]["mean_ci95"]
    falls = amp.get("fall_rate", {}).get("values", [])
    name = label.removesuffix(" (m)")
    text = [f"**Interim: {remaining} run(s) still to run.**"] if remaining else []
    text += [f"At {budget} samples per run, amp's {name} is {_fmt(m, h)} m over "
            f"{amp['seeds']} seed(s)" + (f", fall rate at most {max(falls):.3f} on every seed"
                                         if falls else "") + "."]
    if playback and primary in playback:
        text.append(f"Exact imitation of the training clip (played back without physics) "
                    f"scores {playback[primary]:.3f} m there.")
    changes = [v for v in CHANGES if "vs_amp" in summary.get(v, {})]
    lower = [v for v in changes if is_real(summary[v]["vs_amp"])
             and summary[v]["vs_amp"]["diff_ci95"][0] < 0]
    higher = [v for v in changes if is_real(summary[v]["vs_amp"]) and v not in lower]
    named: list[str] = []
    if lower:
        named = lower
        text.append("Lower walking pose error than amp, resolved at this budget: "
                    + "; ".join(_against(v, summary[v]) for v in lower) + ".")
    elif changes:
        best = min(changes, key=lambda v: summary[v]["vs_amp"]["diff_ci95"][0])
        if summary[best]["vs_amp"]["diff_ci95"][0] < 0:
            named = [best]
            text.append("No change to AMP lowers the error distinguishably from amp; the "
                        f"largest lowering is {_against(best, summary[best])}, within what "
                        "the seeds resolve.")
        else:
            text.append("No change to AMP has a lower mean error than amp.")
    # a lower pose error bought with worse heading following is part of the answer
    task = [v for v in named if "task_reward" in summary[v]]
    if task and "task_reward" in amp:
        text.append("Task reward (heading following): " + ", ".join(
            f"{v} {summary[v]['task_reward']['mean_ci95'][0]:.3f}" for v in task)
            + f", amp {amp['task_reward']['mean_ci95'][0]:.3f}.")
    if higher:
        text.append("Resolved as higher than amp: "
                    + "; ".join(_against(v, summary[v]) for v in higher) + ".")
    # the custom data, then what frame-by-frame imitation reaches; neither counts as a change
    for variant, lead in (("amp-data", "The custom data"),
                          ("tracking", "The tracking baseline (follows the clip frame by frame, "
                                       "no heading task)")):
        if "vs_amp" in summary.get(variant, {}):
            e = summary[variant]
            text.append(f"{lead}: {_against(variant, e)}, "
                        + ("resolved" if is_real(e["vs_amp"]) else "not distinguishable from amp")
                        + ".")
    fallen = [v for v, e in summary.items() if not walks(e)]
    if fallen:
        text.append(f"Did not learn to walk at this budget: {', '.join(fallen)}.")
    return " ".join(text)


def verdict(variant: str, entry: dict) -> str:
    """One line on the arm against amp, from its numbers only."""
    flag = "" if walks(entry) else "did not learn to walk at this budget (fall rate ≥ 0.5); "
    if "vs_amp" not in entry:
        return flag.rstrip("; ")
    v = entry["vs_amp"]
    size, ci = _difference(v)
    real = is_real(v)
    apart = "; every seed on the same side of every amp seed" if v["separated"] else ""
    if v["separated"] and not real:  # an ordering that still does not resolve: say why
        apart += (f", with fewer than {FLOOR_SEEDS} seeds a side" if min(v["seeds"]) < FLOOR_SEEDS
                  else ", but the 95% interval includes 0")
    return (f"{flag}{size} than amp" + (f" ({ci})" if ci else "") + f", p = {v['p']:.3f}, "
            + (f"g = {v['hedges_g']:+.2f}" if math.isfinite(v["hedges_g"]) else "g undefined")
            + f"{apart}: "
            + ("a real difference at this budget" if real else "not distinguishable from amp"))


def separated(a: list[float], b: list[float]) -> bool:
    """All of `a` below all of `b`, or all above, with at least 2 values a side: the strongest
    ordering seeds can show (with 3 a side it is exactly the permutation test's smallest p,
    0.1)."""
    return min(len(a), len(b)) >= 2 and (max(a) < min(b) or min(a) > max(b))


def _setup(results: list[dict]) -> list[str]:
    commits, hosts = {}, {}
    for r in results:
        for seg in (r.get("provenance") or {}).get("segments") or []:
            commits[str(seg.get("commit"))[:7] + (" (dirty)" if seg.get("dirty") else "")] = 1
            hosts[f"{seg.get('host_cores')} cores, {seg.get('cpu') or 'CPU not recorded'}"] = 1
    return [f"Commits of the runs: {', '.join(commits) or 'not recorded'}; machines: "
            f"{'; '.join(hosts) or 'not recorded'}."]


def _table(summary: dict[str, dict], keys: list[tuple[str, str]], samples: bool = False
           ) -> list[str]:
    """Means over seeds; `samples`: also samples and training minutes per run."""
    extra = " samples / run | training min / run |" if samples else ""
    lines = ["| arm | seeds | " + " | ".join(n for _, n in keys) + " |" + extra,
             "|" + " --- |" * (len(keys) + 2 + 2 * samples)]
    for variant, e in summary.items():
        cells = [_fmt(*e[k]["mean_ci95"], rate=k in RATES) if k in e else "–" for k, _ in keys]
        if samples:
            done = [x for x in e["samples"] if x is not None]
            wall = [x for x in e["wall_clock_s"] if x is not None and math.isfinite(x)]
            cells += [f"{int(sum(done) / max(len(done), 1)):,}",
                      f"{sum(wall) / len(wall) / 60:.0f}" if wall else "–"]
        lines.append(f"| {variant} | {e['seeds']} | " + " | ".join(cells) + " |")
    return lines


def _playback_row(playback: dict | None, keys: list[tuple[str, str]], motion: str,
                  samples: bool = False) -> list[str]:
    """The training clip played back as a row of `_table`'s columns (pose errors only)."""
    if not playback:
        return []
    cells = [f"{playback[k]:.3f}" if k in playback else "–" for k, _ in keys]
    return [f"| {motion} played back | – | " + " | ".join(cells) + " |"
            + (" – | – |" if samples else "")]


def _reach(values: list[int | None]) -> str:
    hits = [s for s in values if s is not None]
    return (f"{statistics.median(hits) / 1e6:.1f}M; {len(hits)}/{len(values)}" if hits
            else f"–; 0/{len(values)}")


def _per_seed(results: list[dict], primary: str, label: str) -> list[str]:
    """Every run's own numbers: the final checkpoint and, labelled, the run's best.pt (chosen
    on the periodic evaluations' seed, evaluated on the final evaluation's)."""
    def cell(d: dict | None, key: str) -> str:
        return f"{d[key]:.4f}" if d and key in d else "–"

    lines = ["### Per run", "", f"Primary metric: {label}.", "",
             "| run | samples | last.pt: primary | last.pt: fall rate | best.pt: primary | "
             "best.pt: fall rate |", "| --- | --- | --- | --- | --- | --- |"]
    for r in results:
        best = r.get("best")
        lines.append(f"| {r['variant']}-s{r['seed']} | {r.get('samples', 0):,} | "
                     f"{cell(r, primary)} | {cell(r, 'fall_rate')} | {cell(best, primary)} | "
                     f"{cell(best, 'fall_rate')} |")
    return [*lines, ""]


def write_report(args, results: list[dict], remaining: tuple[str, ...] = (),
                 playback: dict | None = None) -> None:
    """report.md, summary.md, results.json and the figures; `playback`: the training clip
    played back (`playback_score`), a row under the arms."""
    out: Path = args.out
    references = tuple(getattr(args, "reference", ()) or ())
    primary = primary_key(references)
    training = reference_name(args.motion)
    summary = summarise(results, primary, training)
    (out / "results.json").write_text(json.dumps({"runs": results, "summary": summary,
                                                  "playback": playback}, indent=2, default=str))
    keys = metric_keys(results, primary, training)
    title = f"# Comparison: {args.variants} (task {args.task}, motion {args.motion}"
    lines = [title + (f", custom data {args.dataset})" if args.dataset else ")"), "",
             "Question: can walking pose error be reduced by custom training data or by "
             "changes to AMP (Adaptive, Hierarchical)?", "",
             f"Budget per run: {args.budget}; {args.seeds} seed(s); final checkpoint (last.pt) "
             f"evaluated on {args.episodes} episodes, {args.seconds:g} s cap, deterministic "
             f"policy, evaluation seed 1234. Primary metric: {dict(keys)[primary]}; pose errors "
             "in the heading frame unless marked 'world axes'.",
             *(["The tracking arm imitates the clip without a task (its reference fixes the "
                "path, so it cannot follow heading commands); it has no task metrics."]
               if "tracking" in args.variants and args.task == "heading" else []),
             *([f"Evaluation references: training clip {args.motion}; "
                + ", ".join(f"{reference_name(r)}" + (" (primary)" if i == 0 else "")
                            for i, r in enumerate(references)) + "."] if references else []),
             *([f"The amp-data arm trains on {args.dataset}; its 'training clip' columns are "
                f"against {args.motion} like every other arm's."] if args.dataset else []),
             *_setup(results), ""]
    if remaining:
        lines += [f"**Incomplete**: {len(remaining)} run(s) still to run: "
                  f"{', '.join(remaining)}.", ""]
    main = [(k, n) for k, n in keys if not world_axes(k)]
    table = _table(summary, main, samples=True) + _playback_row(playback, main, args.motion, True)
    lines += table
    lines += ["", "Mean ± half-width of the 95% Student-t interval over seeds (fall rate: "
              "[interval clipped to 0-1])."
              + (f" The row '{args.motion} played back' is the clip itself, kinematically "
                 "(no physics) from the evaluation's starts, scored by the same evaluator: "
                 "what exact imitation of the training clip would score." if playback else "")
              + " Secondary, the AMP formula's world axes (arms that "
              "turn on command are scored partly by the direction they face):", ""]
    world = [(k, n) for k, n in keys if world_axes(k)]
    lines += _table(summary, world) + _playback_row(playback, world, args.motion)
    lines += ["", "| arm | against amp (primary metric) | first fall-free periodic "
              "evaluation | periodic DTW ≤ 0.10 m | periodic DTW ≤ 0.05 m |",
              "| --- | --- | --- | --- | --- |"]
    for variant, e in summary.items():
        lines.append(f"| {variant} | {verdict(variant, e) or '(the baseline)'} | "
                     + " | ".join(_reach(e[f"samples_to_{n}"]) for n, _ in REACH) + " |")
    lines += ["", "Milestones: samples at the first periodic evaluation (training's own, on "
              "its selection seed; heading-frame DTW against the training clip) without falls, "
              "and without falls at or below the DTW threshold; median over the seeds that "
              "reached it.", ""]
    lines += ["Against amp: difference of means with its 95% Welch interval, an exact "
              "two-sided permutation p over all relabellings of the per-seed values (with 3 "
              "seeds a side the smallest p is 0.1, with 5 it is 0.008), Hedges' g. 'Real' "
              "needs an interval that excludes 0 and, besides, p < 0.05 or, with at least 3 "
              "seeds a side, p at its floor of 0.1: every seed of the arm on one side of every "
              f"amp seed (the line says so). {sum('vs_amp' in e for e in summary.values())} "
              "arms are compared with amp, without correction for multiple comparisons.", ""]
    lines += _per_seed(results, primary, dict(keys)[primary])
    paragraph = answer(summary, primary, dict(keys)[primary], args.budget, len(remaining),
                       playback)
    lines += ["## Answer", "", paragraph, ""] if paragraph else []
    against = [f"- {v}: {verdict(v, e)}" for v, e in summary.items() if "vs_amp" in e]
    if against:
        lines += ["Each arm against amp:", "", *against, ""]
    if plot_bands(arm_curves(results, PERIODIC), "periodic DTW pose error, heading frame (m)",
                  out / "learning_curves.png"):
        lines += ["![learning curves: mean over seeds, band min-max](learning_curves.png)", ""]
    falls = arm_curves(results, "eval/fall_rate")
    if plot_bands(falls, "periodic fall rate", out / "fall_rate.png"):
        lines += ["![periodic fall rate: mean over seeds, band min-max](fall_rate.png)", ""]
    alpha = {v: c for v, c in arm_curves(results, "weighting/alpha").items() if "adaptive" in v}
    if plot_bands(alpha, "alpha", out / "alpha.png"):
        lines += ["![alpha of the adaptive arms](alpha.png)", ""]
    (out / "report.md").write_text("\n".join(lines))
    # the README's summary of the comparison (scripts/sync_readme.py copies it there)
    (out / "summary.md").write_text("\n".join([*table, "", paragraph]) + "\n")

"""Comparison report: per-arm means with 95% intervals, each arm against `amp` (difference
with its interval, exact permutation p, Hedges' g), samples to 0.05 m, learning curves over
seeds and alpha of the adaptive arms; every number from the runs' committed artifacts."""

from __future__ import annotations

import json
import math
import statistics
from pathlib import Path

from motionprior import jsonio
from motionprior.eval import noise
from motionprior.eval.figures import arm_curves, plot_bands
from motionprior.eval.stats import (
    bootstrap_ci95,
    hedges_g,
    interquartile_mean,
    mean_ci95,
    permutation_p,
    welch_diff_ci95,
    welch_p,
)
from motionprior.eval.verdicts import FALLS, WALKING_TASK, answer, fmt, verdict
from motionprior.eval.versus import IQM_SEEDS, against_amp, against_table, family, paired
from motionprior.motion.io import reference_name

LABELS = {"dtw_local_pose_error_m": "DTW vs training clip (m)",
          "dtw_pose_error_m": "DTW vs training clip, world axes (m)",
          "local_pose_error_m": "time-aligned (m)",
          "pose_error_m": "time-aligned, world axes (m)", "fall_rate": "fall rate",
          "task_reward": "task reward", "heading_speed_error_mps": "speed error (m/s)",
          "heading_direction_error_rad": "direction error (rad)"}
RATES = {"fall_rate", FALLS}  # bounded in [0, 1]: their intervals are clipped to it
THRESHOLD_M = 0.05
REACH = (("walk", math.inf), ("0.10", 0.10), ("0.05", THRESHOLD_M))
"""Milestones of the periodic evaluations: the first without falls, then DTW thresholds."""
WALKING = "walking/"
"""Prefix of the numbers under the constant walking command (`policy_eval.walking_view`)."""
PERIODIC = "eval/dtw_local_pose_error_m"
"""The periodic evaluations' DTW (heading frame, against the training clip)."""


def primary_key(references: tuple[str, ...]) -> str:
    """Walking DTW in the heading frame against the first extra reference (the study's walk),
    else the training clip: under the constant walking command, so a task policy is scored
    walking, not turning; heading frame, so its facing is not scored."""
    return f"{WALKING}dtw_local_pose_error_m" + (f"/{reference_name(references[0])}"
                                                 if references else "")


def _label(key: str) -> str:
    lead = "walking: " if key.startswith(WALKING) else ""
    key = key.removeprefix(WALKING)
    if key in LABELS:
        return lead + LABELS[key]
    return f"{lead}DTW vs {key.split('/', 1)[-1]} (m)"


def metric_groups(results: list[dict], primary: str, training: str = ""
                  ) -> dict[str, list[tuple[str, str]]]:
    """The reported metrics in three tables: "walking" (primary first), "task" (the
    evaluation under the task's own commands) and "world" (the AMP formula's world axes: the
    AMP paper's Table 3 setting for arms without a task). A reference named like the training
    clip (`training`) is left out: "DTW vs training clip" already measures it."""
    present = {k for r in results for k in r}
    refs = sorted(k for k in present if k.startswith("dtw_local_pose_error_m/")
                  and k != f"dtw_local_pose_error_m/{training}")
    dtw = ["dtw_local_pose_error_m", *refs]
    walking = [primary] + [WALKING + k for k in dtw if WALKING + k != primary] + [FALLS,
                                                                                   WALKING_TASK]
    task = [*refs, "dtw_local_pose_error_m", "fall_rate", "task_reward",
            "heading_speed_error_mps", "heading_direction_error_rad"]
    world = ["dtw_pose_error_m", "pose_error_m", "local_pose_error_m"]
    return {name: [(k, _label(k)) for k in keys if k in present]
            for name, keys in (("walking", walking), ("task", task), ("world", world))}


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


def summarise(results: list[dict], primary: str = "walking/dtw_local_pose_error_m",
              training: str = "") -> dict[str, dict]:
    """Per arm: each metric's per-seed values (`noise.run_value`: the mean of the kept final
    checkpoints where a run has them) with their mean and 95% interval, and the primary
    metric against amp's."""
    keys = [k for group in metric_groups(results, primary, training).values() for k, _ in group]
    out: dict[str, dict] = {}
    for variant in dict.fromkeys(r["variant"] for r in results):
        rows = [r for r in results if r["variant"] == variant]
        entry: dict = {"seeds": len(rows), "samples": [r.get("samples") for r in rows],
                       "wall_clock_s": [r.get("wall_clock_s") for r in rows],
                       **{f"samples_to_{name}": [samples_to(Path(r["run"]), t) for r in rows]
                          for name, t in REACH}}
        for key in keys:
            scored = [(r["seed"], v) for r, v in ((r, noise.run_value(r, key)) for r in rows)
                      if v is not None]
            if scored:
                vals = [v for _, v in scored]
                entry[key] = {"values": vals, "seeds": [s for s, _ in scored],
                              "mean_ci95": mean_ci95(vals)}
        if primary in entry:  # the primary metric's bootstrap interval, and its IQM
            vals = entry[primary]["values"]
            entry[primary]["bootstrap_ci95"] = bootstrap_ci95(vals)
            if len(vals) >= IQM_SEEDS:
                entry[primary]["iqm"] = interquartile_mean(vals)
        out[variant] = entry
    base = out.get("amp", {}).get(primary)
    for variant, entry in out.items():
        if variant != "amp" and base and primary in entry:
            a, b = entry[primary]["values"], base["values"]
            entry["vs_amp"] = {"diff_ci95": welch_diff_ci95(a, b), "p": permutation_p(a, b),
                               "welch_p": welch_p(a, b), "hedges_g": hedges_g(a, b),
                               "seeds": [len(a), len(b)],
                               "paired": paired(entry[primary], base)}
    against_amp(out, primary)
    return out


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
        cells = [fmt(*e[k]["mean_ci95"], rate=k in RATES) if k in e else "–" for k, _ in keys]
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
    # a clip played back walks as it was captured: the walking columns are its scores too
    cells = [f"{playback[k.removeprefix(WALKING)]:.3f}" if k.removeprefix(WALKING) in playback
             and "pose_error" in k else "–" for k, _ in keys]
    return [f"| {motion} played back | – | " + " | ".join(cells) + " |"
            + (" – | – |" if samples else "")]


def _reach(values: list[int | None]) -> str:
    hits = [s for s in values if s is not None]
    return (f"{statistics.median(hits) / 1e6:.1f}M; {len(hits)}/{len(values)}" if hits
            else f"–; 0/{len(values)}")


def _per_seed(results: list[dict], primary: str, label: str,
              trends: dict[str, list[float]]) -> list[str]:
    """Every run's own numbers: its final policy under the walking command on two evaluation
    seeds, the mean over its kept final checkpoints, and under the task's own commands."""
    def cell(d: dict | None, key: str) -> str:
        return f"{d[key]:.4f}" if d and key in d else "–"

    def tail_cell(r: dict, key: str) -> str:
        n = len(noise.tail_values(r, key))
        return f"{noise.run_value(r, key):.4f} ({n})" if n else "–"

    k = primary.removeprefix(WALKING)
    lines = ["### Per run", "", f"Primary metric: {label}.", "", "| run | samples | walking, "
             "final policy | walking, 2nd evaluation seed | walking, mean of final checkpoints "
             "| walking fall rate, final policy | walking fall rate, mean of final checkpoints "
             "| task's commands | walking, trend over final checkpoints (mm per 1M samples) |",
             "| --- " * 9 + "|"]
    for r in results:
        trend = noise.tail_trend(r, primary)
        lines.append(f"| {r['variant']}-s{r['seed']} | {r.get('samples', 0):,} | "
                     f"{cell(r, primary)} | {cell(r.get('seed2'), k)} | {tail_cell(r, primary)} | "
                     f"{cell(r, FALLS)} | {tail_cell(r, FALLS)} | {cell(r, k)} | "
                     + (f"{trend * 1000:+.1f} |" if trend is not None else "– |"))
    if trends:
        arms = ", ".join(f"{v} {1000 * statistics.median(t):+.1f} ({len(t)})"
                         for v, t in trends.items())
        lines += ["", "Trend: the least-squares slope of the primary metric over a run's kept "
                  f"final checkpoints; median per arm in mm per 1M samples (seeds): {arms}. A "
                  "negative trend means the run's pose error was still falling at its budget: "
                  "the arms are compared at that budget, not where they would settle."]
    return [*lines, ""]


def _falling(arm_trends: dict[str, list[float]], budget: str) -> str:
    """The answer's caveat: in how many AMP-arm runs the primary metric still had a negative
    trend over the kept final checkpoints (`noise.arm_trends`); '' when none has a trend."""
    trends = [t for v, ts in arm_trends.items() if v not in noise.BASELINES for t in ts]
    if not trends:
        return ""
    return (f"The primary metric's trend over a run's kept final checkpoints was negative in "
            f"{sum(t < 0 for t in trends)} of {len(trends)} AMP-arm runs (per arm: the per-run "
            f"table's Trend): the arms are compared at {budget} samples, not where they would "
            "settle.")


def _achieved(summary: dict[str, dict], primary: str, arms: int) -> tuple[dict, str]:
    """What this comparison's own run scores resolve (`noise.achieved`), and its sentence."""
    scores = {v: dict(zip(e[primary]["seeds"], e[primary]["values"], strict=True))
              for v, e in summary.items() if v not in noise.BASELINES and primary in e}
    answered = family(summary)
    a = noise.achieved(scores, answered, arms)
    if not (answered and math.isfinite(a["unpaired_m"])):
        return a, ""
    analysis = summary[answered[0]]["vs_amp"]["analysis"]
    text = (f"Achieved, from this comparison's own run scores: their within-arm sd is "
            f"{1000 * math.sqrt(a['v_scores']):.1f} mm ({a['df_scores']} df), so {a['seeds']} "
            f"seeds per arm resolve {1000 * a['unpaired_m']:.1f} mm unpaired")
    if math.isfinite(a["paired_m"]):
        text += (f"; the per-seed differences from amp have sd "
                 f"{1000 * math.sqrt(a['v_diff']):.1f} mm ({a['df_diff']} df), so "
                 f"{a['pairs']} pairs resolve {1000 * a['paired_m']:.1f} mm paired")
    return a, text + f" (80 % power at 0.05 / {arms}; the analysis above is {analysis})."


def _noise(results: list[dict], borrowed: list[dict], primary: str, seeds: int,
           arms: int, summary: dict[str, dict]) -> tuple[list[str], dict, str]:
    """The noise budget section, its numbers, and the answer's sentence on resolving power."""
    b = noise.budget(results, primary, borrowed)
    k = b["checkpoints_per_run"]
    v_design, v_five = noise.run_variance(b, k), noise.run_variance(b, 5)
    design = noise.min_difference(v_design, seeds, arms)
    b.update(design_seeds=seeds, comparisons=arms, min_difference_m=design,
             min_difference_uncorrected_m=noise.min_difference(v_design, seeds, 1),
             seeds_for_5mm=noise.seeds_for(0.005, v_design, arms),
             seeds_for_5mm_mean_of_5=noise.seeds_for(0.005, v_five, arms))

    def mm(v: float) -> str:
        return f"{1000 * math.sqrt(v):.1f}" if math.isfinite(v) else "not measured"

    score = (f"the mean of {k} final checkpoints" if k > 1 else "the final policy alone")
    lines = ["## Noise budget", "", f"Primary metric, {primary}; sd in mm; the AMP arms "
             f"({' and '.join(noise.BASELINES)} left out: their spread is their own).", "",
             "| source | sd (mm) | degrees of freedom | measured by |", "| --- | --- | --- | --- |",
             f"| evaluation seed | {mm(b['v_eval'])} | {b['df_eval']} | final policies on "
             "evaluation seeds 1234 and 4321 |",
             f"| checkpoint | {mm(b['v_checkpoint'])} | {b['df_checkpoint']} | the kept final "
             "checkpoints of a run (5 over its last 10 % of samples), less the evaluation seed |",
             f"| training seed | {mm(b['v_seed'])} | {b['df_within']} | the within-arm spread "
             f"of final policies ({mm(b['v_within'])}"
             + (" mm" if math.isfinite(b["v_within"]) else "") + "), less the two above |", ""]
    if borrowed:
        lines += [f"Evaluation-seed and checkpoint parts include {len(borrowed)} run(s) of "
                  + ", ".join(sorted({str(Path(r['run']).parent.parent) for r in borrowed}))
                  + " (same setting, final checkpoints kept).", ""]
    if b["seed_clamped"]:
        lines += ["The within-arm spread of these final policies is smaller than the checkpoint "
                  "and evaluation parts together, so the training-seed part is clamped at 0: "
                  "the seeds here understate the spread one run's final checkpoint has, and the "
                  "resolvable differences below are optimistic.", ""]
    beside = noise.beside(results, borrowed, primary)
    lines += [beside, ""] if beside else []
    power = ""
    if math.isfinite(design):
        five = b["seeds_for_5mm_mean_of_5"]
        power = (f"This design ({seeds} seeds per arm, each run scored by {score}, "
                 f"tested at Holm's strictest level 0.05 / {arms}) resolves differences of "
                 f"{1000 * design:.1f} mm with 80 % power (two-sided 0.05); 5 mm would need "
                 f"{b['seeds_for_5mm'] or 'over 200'} seeds per arm"
                 + (f", or {five} with each run scored by the mean of 5 final checkpoints"
                    if five and k == 1 else "") + ".")
        lines += [power + f" Uncorrected: {1000 * b['min_difference_uncorrected_m']:.1f} mm. "
                  "Checkpoints are treated as independent draws, so averaging them is credited "
                  "at most.", ""]
    b["achieved"], reached = _achieved(summary, primary, arms)
    lines += [reached, ""] if reached else []
    sentence = " ".join(x for x in (beside, power, reached) if x)
    return lines, b, sentence


def write_report(args, results: list[dict], remaining: tuple[str, ...] = (),
                 playback: dict | None = None, borrowed: list[dict] = ()) -> list[Path]:
    """Write report.md, summary.md, results.json and the figures, and return their paths (the
    figures only where there was something to draw); `playback`: the training clip
    played back (`playback_score`), a row under the arms; `borrowed`: runs of another folder
    in the same setting for the noise budget (`compare --noise-from`)."""
    out: Path = args.out
    references = tuple(getattr(args, "reference", ()) or ())
    primary = primary_key(references)
    training = reference_name(args.motion)
    summary = summarise(results, primary, training)
    groups = metric_groups(results, primary, training)
    labels = {k: n for g in groups.values() for k, n in g}
    noise_lines, budget, power = _noise(results, list(borrowed), primary, args.seeds,
                                        max(1, len(family(summary))), summary)
    jsonio.write(out / "results.json", {"runs": results, "summary": summary,
                                        "playback": playback, "noise": budget})
    title = f"# Comparison: {args.variants} (task {args.task}, motion {args.motion}"
    # the arms that follow the clip's reference: no heading task
    imitators = [v for v in noise.BASELINES if v in args.variants.split(",")]
    lines = [title + (f", custom data {args.dataset})" if args.dataset else ")"), "",
             "Question: can walking pose error be reduced by custom training data or by "
             "changes to AMP (Adaptive, Hierarchical)?", "",
             f"Budget per run: {args.budget}; {args.seeds} seed(s)"
             + (f" (tracking {args.tracking_seeds})" if getattr(args, "tracking_seeds", 0)
                else "") + ". Each final policy is "
             f"evaluated on {args.episodes} episodes, {args.seconds:g} s cap, deterministic, "
             "evaluation seed 1234, twice from the same starts: under the task's own commands "
             "and under a constant walking command (the initial facing, at the primary "
             "reference's mean speed), which is primary: it scores walking, not turning. "
             "A run's score is the mean over its kept final checkpoints where it kept them, "
             f"else its final policy (last.pt). Primary metric: {labels[primary]}. Pose error "
             "is the phase-robust DTW of `motion.pose_error.reference_match` (evaluator 2), in "
             "the heading frame unless marked 'world axes'.",
             *([f"The {imitators[0]} arm imitates the clip without a task (its reference "
                "fixes the path); its one evaluation is both." if len(imitators) == 1 else
                "The tracking and add arms imitate the clip without a task (their reference "
                "fixes the path); their one evaluation is both."]
               if imitators and args.task != "none" else []),
             *([f"Evaluation references: training clip {args.motion}; "
                + ", ".join(f"{reference_name(r)}" + (" (primary)" if i == 0 else "")
                            for i, r in enumerate(references)) + "."] if references else []),
             *([f"The amp-data arm trains on {args.dataset}; its 'training clip' columns are "
                f"against {args.motion} like every other arm's."] if args.dataset else []),
             *_setup(results), ""]
    design = getattr(args, "design", None)
    if design is not None:  # fixed before the first run
        lines += ["## Design (fixed before the first run; amendments, if any, at its end)", "",
                  Path(design).read_text().strip(), ""]
    if remaining:
        lines += [f"**Incomplete**: {len(remaining)} run(s) still to run: "
                  f"{', '.join(remaining)}.", ""]
    walking = groups["walking"]
    table = (_table(summary, walking, samples=True)
             + _playback_row(playback, walking, args.motion, True))
    lines += ["### Walking (primary)", "", *table]
    lines += ["", "Mean ± half-width of the 95% Student-t interval over seeds (fall rate: "
              "[interval clipped to 0-1]), each run scored by the mean over its kept final "
              "checkpoints (the per-run table below gives its final policy beside it; the "
              "tables under the task's commands and in world axes score the final policy)."
              + (f" The row '{args.motion} played back' is the clip itself, kinematically "
                 "(no physics) from the evaluation's starts, scored by the same evaluator: "
                 "what exact imitation of the training clip would score." if playback else ""),
              "", "### Under the task's own commands (turning)", "",
              *_table(summary, groups["task"]), *_playback_row(playback, groups["task"],
                                                                args.motion),
              "", "### World axes (the AMP formula as written; the AMP paper's Table 3 "
              "setting for arms without a task: DTW against the training clip)", "",
              *_table(summary, groups["world"]), *_playback_row(playback, groups["world"],
                                                                 args.motion), ""]
    lines += ["| arm | against amp (primary metric) | first fall-free periodic "
              "evaluation | periodic DTW ≤ 0.10 m | periodic DTW ≤ 0.05 m |",
              "| --- | --- | --- | --- | --- |"]
    for variant, e in summary.items():
        lines.append(f"| {variant} | {verdict(variant, e) or '(the baseline)'} | "
                     + " | ".join(_reach(e[f"samples_to_{n}"]) for n, _ in REACH) + " |")
    lines += ["", "Milestones: samples at the first periodic evaluation (training's own, on "
              "its selection seed, by the evaluator of the code that trained the run; "
              "heading-frame DTW against the training clip) without falls, and without falls "
              "at or below the DTW threshold; median over the seeds that reached it.", ""]
    lines += against_table(summary, primary)
    trends = noise.arm_trends(results, primary)  # the per-run table's and the answer's
    lines += _per_seed(results, primary, labels[primary], trends)
    lines += noise_lines
    paragraph = answer(summary, primary, labels[primary], args.budget, len(remaining),
                       playback, " ".join(x for x in (_falling(trends, args.budget),
                                                      power) if x))
    lines += ["## Answer", "", paragraph, ""] if paragraph else []
    alpha = {v: c for v, c in arm_curves(results, "weighting/alpha").items() if "adaptive" in v}
    written = [out / "results.json", out / "report.md", out / "summary.md"]
    for curves, what, name, caption in (
            (arm_curves(results, PERIODIC), "periodic DTW pose error, heading frame (m)",
             "learning_curves", "learning curves: mean over seeds, band min-max"),
            (arm_curves(results, "eval/fall_rate"), "periodic fall rate", "fall_rate",
             "periodic fall rate: mean over seeds, band min-max"),
            (alpha, "alpha", "alpha", "alpha of the adaptive arms")):
        if plot_bands(curves, what, out / f"{name}.png"):
            lines += [f"![{caption}]({name}.png)", ""]
            written.append(out / f"{name}.png")
    (out / "report.md").write_text("\n".join(lines))
    # the README's summary of the comparison (scripts/sync_readme.py copies it there)
    (out / "summary.md").write_text("\n".join([*table, "", paragraph]) + "\n")
    return written

"""Arms against amp beyond the verdicts: the pairing by seed, Holm's correction over the arms,
the share of the amp -> tracking gap an arm closes, and their table in the report."""

from __future__ import annotations

import math

from motionprior.eval.stats import holm, paired_diff_ci95, paired_permutation_p, pearson_r
from motionprior.eval.verdicts import CHANGES

IQM_SEEDS = 8
"""Arms with at least this many seeds also report the interquartile mean."""


def paired(arm: dict, amp: dict) -> dict:
    """The arm against amp on the seeds both ran (a seed gives both the same starts and, where
    shapes allow, initial weights): paired difference, sign-flip p, and the correlation that
    says whether pairing helps."""
    mine = dict(zip(arm["seeds"], arm["values"], strict=True))
    theirs = dict(zip(amp["seeds"], amp["values"], strict=True))
    common = sorted(set(mine) & set(theirs))
    a, b = [mine[s] for s in common], [theirs[s] for s in common]
    return {"pairs": len(common), "diff_ci95": paired_diff_ci95(a, b),
            "p": paired_permutation_p(a, b), "r": pearson_r(a, b)}


def against_amp(summary: dict[str, dict], primary: str) -> None:
    """Holm's correction over every arm compared with amp (of the permutation p, paired where
    the arms' seeds correlate with amp's on average, else independent), and the share of the
    amp -> tracking gap each arm closes."""
    arms = [v for v, e in summary.items() if "vs_amp" in e]
    rs = [summary[v]["vs_amp"]["paired"]["r"] for v in arms]
    rs = [r for r in rs if math.isfinite(r)]
    use_pairs = bool(rs) and sum(rs) / len(rs) > 0
    ps = [(summary[v]["vs_amp"]["paired"] if use_pairs else summary[v]["vs_amp"])["p"]
          for v in arms]
    amp = summary.get("amp", {}).get(primary, {}).get("mean_ci95", (math.nan,))[0]
    floor = summary.get("tracking", {}).get(primary, {}).get("mean_ci95", (math.nan,))[0]
    for v, adjusted in zip(arms, holm(ps), strict=True):
        e = summary[v]["vs_amp"]
        e["analysis"] = "paired" if use_pairs else "independent"
        e["p_holm"] = adjusted
        mean = summary[v][primary]["mean_ci95"][0]
        e["gap_share"] = ((amp - mean) / (amp - floor) if math.isfinite(floor) and amp != floor
                          else math.nan)


def against_table(summary: dict[str, dict], primary: str) -> list[str]:
    """Each arm's primary metric (mean, 95% bootstrap interval over seeds, IQM) and against
    amp: paired and independent differences, the p-values, Holm's correction, Hedges' g and
    the share of the amp -> tracking gap closed."""
    def num(x: float, digits: int = 4) -> str:
        return f"{x:.{digits}f}" if math.isfinite(x) else "–"

    def pm(d: tuple[float, float]) -> str:
        return f"{d[0]:+.4f} ± {d[1]:.4f}" if math.isfinite(d[1]) else f"{d[0]:+.4f}"

    lines = ["### Primary metric per arm, and against amp", "",
             "| arm | seeds | mean [95% bootstrap interval] | IQM | vs amp, paired by seed "
             "(pairs, r) | vs amp, Welch | permutation p (paired / independent) | Welch p | "
             "Holm p | Hedges' g | share of the amp → tracking gap |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for variant, e in summary.items():
        if primary not in e:
            continue
        mean, low, high = e[primary]["bootstrap_ci95"]
        cells = [f"{mean:.4f} [{num(low)}, {num(high)}]", num(e[primary].get("iqm", math.nan))]
        v = e.get("vs_amp")
        if v:
            pr = v["paired"]
            cells += [f"{pm(pr['diff_ci95'])} ({pr['pairs']}, {num(pr['r'], 2)})",
                      pm(v["diff_ci95"]), f"{num(pr['p'], 3)} / {num(v['p'], 3)}",
                      num(v["welch_p"], 3), f"{num(v['p_holm'], 3)} ({v['analysis']})",
                      num(v["hedges_g"], 2), num(v["gap_share"], 2)]
        else:
            cells += ["(amp)"] + ["–"] * 6
        lines.append(f"| {variant} | {e['seeds']} | " + " | ".join(cells) + " |")
    return lines + ["", "Holm's correction is over every arm compared with amp, of the paired "
                    "permutation p when the arms' per-seed values correlate with amp's on "
                    "average (r > 0), else of the independent one. The gap share is "
                    "(amp - arm) / (amp - tracking): 1 closes the whole gap to the tracking "
                    "baseline, 0 none, below 0 widens it.", ""]


ANSWERED = (*CHANGES, "amp-data", "amp-mirror")
"""The arms the study's answer names: the changes to AMP and the custom data."""


def holm_answer(summary: dict[str, dict]) -> str:
    """The answer per change and per custom dataset, Holm-corrected: lowers or raises the
    error by D (with its 95% interval), or no difference larger than X, the far end of the
    interval; '' before any arm is compared with amp."""
    parts, analysis = [], ""
    for v in ANSWERED:
        e = summary.get(v, {}).get("vs_amp")
        if not e or "p_holm" not in e:
            continue
        analysis = e["analysis"]
        d, half = e["paired"]["diff_ci95"] if analysis == "paired" else e["diff_ci95"]
        if not math.isfinite(half):
            parts.append(f"{v}: undecided (too few seeds for an interval)")
            continue
        low, high = 1000 * (d - half), 1000 * (d + half)
        ci = f"95% interval {low:+.1f} to {high:+.1f} mm, Holm p = {e['p_holm']:.3f}"
        if e["p_holm"] < 0.05 and (high < 0 or low > 0):
            parts.append(f"{v} {'lowers' if d < 0 else 'raises'} it by {1000 * abs(d):.1f} mm "
                         f"({ci})")
        elif high < 0 or low > 0:  # the interval alone excludes 0; the corrected test not
            parts.append(f"{v}: {1000 * abs(d):.1f} mm {'lower' if d < 0 else 'higher'}, not "
                         f"resolved after the correction ({ci})")
        else:
            parts.append(f"{v}: no difference larger than {max(abs(low), abs(high)):.1f} mm "
                         f"({ci})")
    if not parts:
        return ""
    m = sum("p_holm" in e.get("vs_amp", {}) for e in summary.values())
    return (f"Holm-corrected over the {m} arms compared with amp ({analysis} by seed): "
            + "; ".join(parts) + ".")

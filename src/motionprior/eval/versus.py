"""Arms against amp, one way for every claim: the pairing by seed, Holm's correction over the
arms the answer is about, the decision (lowers / raises / no difference larger than X), the
share of the amp -> tracking gap an arm closes, and their table in the report."""

from __future__ import annotations

import math

from motionprior.eval.stats import holm, paired_diff_ci95, paired_permutation_p, pearson_r

CHANGES = ("adaptive", "hierarchical", "adaptive-hierarchical", "normadv")
"""The arms that change AMP itself (amp-data and amp-mirror change its data, amp-notask its
task, tracking is the baseline, add a tracking method)."""

IQM_SEEDS = 8
"""Arms with at least this many seeds also report the interquartile mean."""

ANSWERED = (*CHANGES, "amp-data", "amp-mirror")
"""The arms the study's answer is about, Holm's family: the changes to AMP and the custom data.
The others compared with amp (tracking, add, amp-notask) are context, tested uncorrected."""

ALPHA = 0.05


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


def family(summary: dict[str, dict]) -> list[str]:
    """Holm's family: the ANSWERED arms compared with amp, in ANSWERED's order."""
    return [v for v in ANSWERED if "vs_amp" in summary.get(v, {})]


def against_amp(summary: dict[str, dict], primary: str) -> None:
    """For every arm compared with amp: the analysis (paired by seed where the family's per-seed
    values correlate with amp's on average, r > 0, else independent), its difference and p,
    Holm's correction over the family, the decision, and the share of the amp -> tracking gap
    closed."""
    arms = [v for v, e in summary.items() if "vs_amp" in e]
    answered = family(summary)
    rs = [summary[v]["vs_amp"]["paired"]["r"] for v in (answered or arms)]
    rs = [r for r in rs if math.isfinite(r)]
    use_pairs = bool(rs) and sum(rs) / len(rs) > 0

    def chosen(v: str) -> dict:  # the analysis' difference and p
        return summary[v]["vs_amp"]["paired"] if use_pairs else summary[v]["vs_amp"]

    adjusted = dict(zip(answered, holm([chosen(v)["p"] for v in answered]), strict=True))
    amp = summary.get("amp", {}).get(primary, {}).get("mean_ci95", (math.nan,))[0]
    floor = summary.get("tracking", {}).get(primary, {}).get("mean_ci95", (math.nan,))[0]
    for v in arms:
        e = summary[v]["vs_amp"]
        e.update(analysis="paired" if use_pairs else "independent",
                 diff=list(chosen(v)["diff_ci95"]), p_test=chosen(v)["p"], family=v in adjusted)
        if v in adjusted:
            e["p_holm"] = adjusted[v]
        e["decision"] = decide(e)
        mean = summary[v][primary]["mean_ci95"][0]
        e["gap_share"] = ((amp - mean) / (amp - floor) if math.isfinite(floor) and amp != floor
                          else math.nan)


def decide(e: dict) -> str:
    """'lower' or 'higher' (the interval excludes 0 and the p that counts, Holm's for the family
    or the arm's own, is below 0.05), 'unresolved' (the interval alone excludes 0), 'none' (the
    interval contains 0) or 'undecided' (no interval: too few seeds)."""
    d, half = e["diff"]
    if not math.isfinite(half):
        return "undecided"
    excludes = abs(d) > half
    p = e.get("p_holm", e["p_test"])
    if excludes and p < ALPHA:
        return "lower" if d < 0 else "higher"
    return "unresolved" if excludes else "none"


def claim(e: dict, name: str = "") -> str:
    """The decision in words with its numbers, in mm, after `name` when given: 'hierarchical
    lowers the error by 10.0 mm (95% interval -12.1 to -7.9 mm, Holm p = 0.016)' or
    'hierarchical: no difference larger than 6.2 mm (...)'; without a name, the words alone."""
    d, half = e["diff"]
    if e["decision"] == "undecided":
        verb, words = False, "undecided (too few seeds for an interval)"
    else:
        low, high = 1000 * (d - half), 1000 * (d + half)
        p = (f"Holm p = {e['p_holm']:.3f}" if "p_holm" in e
             else f"p = {e['p_test']:.3f}, uncorrected")
        ci = f"95% interval {low:+.1f} to {high:+.1f} mm, {p}"
        size = f"{1000 * abs(d):.1f} mm"
        verb, words = {
            "lower": (True, f"lowers the error by {size} ({ci})"),
            "higher": (True, f"raises the error by {size} ({ci})"),
            "unresolved": (False, f"{size} {'lower' if d < 0 else 'higher'}, not resolved "
                                  f"{'after the correction' if 'p_holm' in e else 'by the test'}"
                                  f" ({ci})"),
            "none": (False, f"no difference larger than {max(abs(low), abs(high)):.1f} mm "
                            f"({ci})")}[e["decision"]]
    if not name:
        return words
    return f"{name} {words}" if verb else f"{name}: {words}"


def against_table(summary: dict[str, dict], primary: str) -> list[str]:
    """Each arm's primary metric (mean, 95% bootstrap interval over seeds, IQM) and against
    amp: paired and independent differences, the p-values, Holm's correction, Hedges' g, the
    share of the amp -> tracking gap closed, and the decision."""
    def num(x: float, digits: int = 4) -> str:
        return f"{x:.{digits}f}" if math.isfinite(x) else "–"

    def pm(d: tuple[float, float]) -> str:
        return f"{d[0]:+.4f} ± {d[1]:.4f}" if math.isfinite(d[1]) else f"{d[0]:+.4f}"

    lines = ["### Primary metric per arm, and against amp", "",
             "| arm | seeds | mean [95% bootstrap interval] | IQM | vs amp, paired by seed "
             "(pairs, r) | vs amp, Welch | permutation p (paired / independent) | Welch p | "
             "Holm p | Hedges' g | share of the amp → tracking gap | decision |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for variant, e in summary.items():
        if primary not in e:
            continue
        mean, low, high = e[primary]["bootstrap_ci95"]
        cells = [f"{mean:.4f} [{num(low)}, {num(high)}]", num(e[primary].get("iqm", math.nan))]
        v = e.get("vs_amp")
        if v:
            pr = v["paired"]
            holm_p = (f"{num(v['p_holm'], 3)} ({v['analysis']})" if "p_holm" in v
                      else f"– (context; {v['analysis']})")
            cells += [f"{pm(pr['diff_ci95'])} ({pr['pairs']}, {num(pr['r'], 2)})",
                      pm(v["diff_ci95"]), f"{num(pr['p'], 3)} / {num(v['p'], 3)}",
                      num(v["welch_p"], 3), holm_p, num(v["hedges_g"], 2),
                      num(v["gap_share"], 2), v["decision"]]
        else:
            cells += ["(amp)"] + ["–"] * 7
        lines.append(f"| {variant} | {e['seeds']} | " + " | ".join(cells) + " |")
    answered = family(summary)
    return lines + ["", f"The analysis is paired by seed (sign-flip permutation p) when the "
                    "per-seed values of the arms the answer is about correlate with amp's on "
                    "average (r > 0), else independent (permutation p over relabellings); its "
                    "difference and p decide. Holm's correction is over the "
                    f"{len(answered)} arm(s) the answer is about"
                    + (f" ({', '.join(answered)})" if answered else "") + "; tracking, add and "
                    "amp-notask are context, tested uncorrected. Decision: lower / higher "
                    "(the 95% interval excludes 0 and p < 0.05), unresolved (the interval "
                    "alone excludes 0), none (it contains 0). The gap share is "
                    "(amp - arm) / (amp - tracking): 1 closes the whole gap to the tracking "
                    "baseline, 0 none, below 0 widens it.", ""]


def holm_answer(summary: dict[str, dict]) -> str:
    """The answer per change and per custom dataset: lowers or raises the error by D (with its
    95% interval and Holm's p), or no difference larger than X, the far end of the interval;
    '' before any of them is compared with amp."""
    answered = family(summary)
    if not answered:
        return ""
    analysis = summary[answered[0]]["vs_amp"]["analysis"]
    return (f"Holm-corrected over the {len(answered)} arm(s) the answer is about ({analysis} by "
            "seed): " + "; ".join(claim(summary[v]["vs_amp"], v) for v in answered) + ".")

"""A comparison's verdicts, from its summary alone: each arm against amp ('real' or not,
and why), and the answer paragraph."""

from __future__ import annotations

import math

NO_WALK = 0.5
"""An arm whose mean walking fall rate is at least this did not learn to walk at the budget."""
FALLS = "walking/fall_rate"


def fmt(mean: float, half: float, rate: bool = False) -> str:
    if not math.isfinite(mean):
        return "–"
    if not math.isfinite(half):
        return f"{mean:.3f}"
    if rate:
        return f"{mean:.3f} [{max(0.0, mean - half):.3f}, {min(1.0, mean + half):.3f}]"
    return f"{mean:.3f} ± {half:.3f}"


def walks(entry: dict) -> bool:
    return FALLS not in entry or entry[FALLS]["mean_ci95"][0] < NO_WALK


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
"""The arms that change AMP itself (amp-data and amp-mirror change its data, amp-notask its
task, tracking is the baseline, add a tracking method)."""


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
           remaining: int = 0, playback: dict | None = None, power: str = "") -> str:
    """The answer paragraph, composed from the summary only (no typed numbers); '' without
    an amp arm."""
    amp = summary.get("amp")
    if not amp or primary not in amp:
        return ""
    m, h = amp[primary]["mean_ci95"]
    falls = amp.get(FALLS, {}).get("values", [])
    name = label.removesuffix(" (m)")
    text = [f"**Interim: {remaining} run(s) still to run.**"] if remaining else []
    text += [f"At {budget} samples per run, amp's {name} is {fmt(m, h)} m over "
            f"{amp['seeds']} seed(s)" + (f", fall rate at most {max(falls):.3f} on every seed"
                                         if falls else "") + "."]
    played = (playback or {}).get(primary.removeprefix("walking/"))
    if played is not None:
        text.append(f"Exact imitation of the training clip (played back without physics) "
                    f"scores {played:.3f} m there.")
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
    # the custom data, the task's cost, then what frame-by-frame imitation reaches; none counts
    # as a change
    for variant, lead in (("amp-data", "The custom data"),
                          ("amp-mirror", "The walk with its mirror (the cheapest custom data)"),
                          ("amp-notask", "amp without the task (what the task costs)"),
                          ("tracking", "The tracking baseline (follows the clip frame by frame, "
                                       "no heading task)"),
                          ("add", "ADD (the tracking reference, its errors weighed by an "
                                  "adversarial differential discriminator, no heading task)")):
        if "vs_amp" in summary.get(variant, {}):
            e = summary[variant]
            text.append(f"{lead}: {_against(variant, e)}, "
                        + ("resolved" if is_real(e["vs_amp"]) else "not distinguishable from amp")
                        + ".")
    fallen = [v for v, e in summary.items() if not walks(e)]
    if fallen:
        text.append(f"Did not learn to walk at this budget: {', '.join(fallen)}.")
    m = comparisons(summary)
    floors = [e["vs_amp"]["p"] for e in summary.values()
              if "vs_amp" in e and is_real(e["vs_amp"]) and e["vs_amp"]["p"] >= 0.05 / m]
    if floors:
        text.append(f"No 'resolved' difference here survives a Bonferroni correction over the "
                    f"{m} comparisons with amp (it needs p < {0.05 / m:.3f}; their "
                    f"permutation p is {min(floors):.3f} or more).")
    if power:
        text.append(power)
    return " ".join(text)


def comparisons(summary: dict[str, dict]) -> int:
    """The number of arms compared with amp (for the Bonferroni correction)."""
    return max(1, sum("vs_amp" in e for e in summary.values()))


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



"""A comparison's words, from its summary alone: each arm's line against amp and the answer
paragraph (the decisions themselves are `versus`'s)."""

from __future__ import annotations

import math

from motionprior.eval.stats import welch_diff_ci95
from motionprior.eval.versus import claim, family, holm_answer

NO_WALK = 0.5
"""An arm whose mean walking fall rate is at least this did not learn to walk at the budget."""
FALLS = "walking/fall_rate"
WALKING_TASK = "walking/task_reward"
TASK = (WALKING_TASK, "task_reward")
"""The task reward beside pose error: under the walking command where evaluated so."""
CONTEXT = (("amp-notask", "amp without the task: what the task costs"),
           ("tracking", "the tracking baseline: follows the clip frame by frame, no task"),
           ("add", "ADD: the tracking reference, its errors weighed by an adversarial "
                   "differential discriminator, no task"))
"""The arms compared with amp that the answer reports beside, never as a change."""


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


def _worse(arm: dict, amp: dict, key: str, higher_is_worse: bool) -> bool:
    """The arm's per-seed values of `key` are worse than amp's, by a 95% Welch interval that
    excludes 0 (uncorrected: a cost is reported, not claimed)."""
    if key not in arm or key not in amp:
        return False
    d, half = welch_diff_ci95(arm[key]["values"], amp[key]["values"])
    return math.isfinite(half) and abs(d) > half and (d > 0) == higher_is_worse


def costs(variant: str, summary: dict[str, dict]) -> str:
    """What an arm's lower pose error came with: its walking fall rate and task reward beside
    amp's, and whether either is worse than amp's."""
    arm, amp = summary[variant], summary["amp"]
    task = next((k for k in TASK if k in arm and k in amp), None)
    parts, worse = [], []
    if FALLS in arm and FALLS in amp:
        parts.append(f"fall rate {arm[FALLS]['mean_ci95'][0]:.3f} (amp "
                     f"{amp[FALLS]['mean_ci95'][0]:.3f})")
        worse += ["more falls"] if _worse(arm, amp, FALLS, True) else []
    if task:
        parts.append(f"task reward {arm[task]['mean_ci95'][0]:.3f} (amp "
                     f"{amp[task]['mean_ci95'][0]:.3f})")
        worse += ["a lower task reward"] if _worse(arm, amp, task, False) else []
    if not parts:
        return ""
    return (f"{variant}'s lower error comes with {', '.join(parts)}: "
            + (f"bought with {' and '.join(worse)} than amp." if worse
               else "no worse than amp's."))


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
    decided = holm_answer(summary)
    text += [decided] if decided else []
    lower = [v for v in family(summary) if summary[v]["vs_amp"]["decision"] == "lower"]
    text += [c for c in (costs(v, summary) for v in lower) if c]
    context = [(v, lead) for v, lead in CONTEXT if "vs_amp" in summary.get(v, {})]
    if context:
        text.append("Beside them: " + "; ".join(
            claim(summary[v]["vs_amp"], f"{v} ({lead})")
            for v, lead in context) + ".")
    fallen = [v for v, e in summary.items() if not walks(e)]
    if fallen:
        text.append(f"Did not learn to walk at this budget: {', '.join(fallen)}.")
    if power:
        text.append(power)
    return " ".join(text)


def verdict(variant: str, entry: dict) -> str:
    """The arm against amp in one line: its decision with the numbers, and Hedges' g."""
    flag = "did not learn to walk at this budget (fall rate ≥ 0.5); " if not walks(entry) else ""
    if "vs_amp" not in entry:
        return flag.rstrip("; ")
    v = entry["vs_amp"]
    g = f"g = {v['hedges_g']:+.2f}" if math.isfinite(v["hedges_g"]) else "g undefined"
    return f"{flag}{claim(v)}, {g}"

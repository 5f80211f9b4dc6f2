"""The noise budget of a comparison's primary metric, and the differences it can resolve.

Three sources of spread in a run's score, separated by what each run recorded:

- evaluation seed: the final policy evaluated on two seeds (`eval_seed2.json`): the variance
  of one evaluation is mean((a - b)^2) / 2 over runs;
- checkpoint: the kept final checkpoints of a run (`eval_tail.json`), pooled within runs,
  less the evaluation-seed part that each of their evaluations carries;
- training seed: the pooled within-arm variance of the runs' final-policy scores, less the
  two parts above (each run's final policy carries both).

A run scored by the mean of its K final checkpoints has variance
v_seed + (v_checkpoint + v_eval) / K (checkpoints treated as independent draws around the
run's level: a lower bound where they are correlated). The smallest difference from amp that
n seeds a side resolve with 80 % power is found with the noncentral t of a two-sided
two-sample t-test at 0.05 / m (Bonferroni over the m arms compared with amp).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy import integrate, optimize, stats


def walking_key(key: str) -> str:
    """The key of a walking number inside "seed2" / "tail" (which hold walking numbers only)."""
    return key.removeprefix("walking/")


def _kept(entry: dict, key: str) -> list[dict]:
    """A run's kept final checkpoints that hold `key`."""
    return [c for c in entry.get("tail", []) if walking_key(key) in c]


def tail_values(entry: dict, key: str) -> list[float]:
    """The values of `key` over a run's kept final checkpoints (those that hold it)."""
    return [c[walking_key(key)] for c in _kept(entry, key)]


def tail_trend(entry: dict, key: str) -> float | None:
    """Least-squares slope of `key` over a run's kept final checkpoints, per million samples:
    negative where the run was still improving at its budget; None with under 2 checkpoints."""
    points = [(c["samples"] / 1e6, c[walking_key(key)]) for c in _kept(entry, key)]
    if len(points) < 2:
        return None
    samples, values = np.array(points).T
    return float(np.polyfit(samples, values, 1)[0])


def arm_trends(entries: list[dict], key: str) -> dict[str, list[float]]:
    """Each arm's `tail_trend`s, in the entries' order, for the runs that have one."""
    trends: dict[str, list[float]] = {}
    for e in entries:
        if (trend := tail_trend(e, key)) is not None:
            trends.setdefault(e["variant"], []).append(trend)
    return trends


def run_value(entry: dict, key: str) -> float | None:
    """A run's score: the mean over its kept final checkpoints where it has them, else its
    final policy's value; None when the run lacks the key."""
    tail = tail_values(entry, key)
    if key.startswith("walking/") and tail:
        return float(np.mean(tail))
    value = entry.get(key)
    return float(value) if value is not None else None


def _pooled(groups: list[list[float]]) -> tuple[float, int]:
    """Pooled sample variance of groups (each about its own mean) and its degrees of freedom."""
    groups = [g for g in groups if len(g) >= 2]
    df = sum(len(g) - 1 for g in groups)
    if not df:
        return float("nan"), 0
    return float(sum(np.var(g, ddof=1) * (len(g) - 1) for g in groups) / df), df


BASELINES = ("tracking", "add")
"""Arms left out of the budget: the tracking baseline and ADD imitate frame by frame, with
their own (much smaller) spread; the budget is that of the AMP arms compared with each other."""


def budget(entries: list[dict], key: str, borrowed: list[dict] = ()) -> dict:
    """The three variances of `key` (a "walking/..." key) over the comparison's run entries
    (BASELINES left out); `borrowed`: entries of other runs in the same setting (e.g. a noise
    run that kept final checkpoints) whose evaluation-seed and checkpoint parts are pooled in."""
    k = walking_key(key)
    entries = [e for e in entries if e["variant"] not in BASELINES]
    both = [*entries, *borrowed]
    pairs = [(e[key], e["seed2"][k]) for e in both if key in e and k in e.get("seed2", {})]
    v_eval = float(np.mean([(a - b) ** 2 / 2 for a, b in pairs])) if pairs else float("nan")
    v_tail, df_tail = _pooled([[c[k] for c in e["tail"] if k in c] for e in both if "tail" in e])
    v_ckpt = max(0.0, v_tail - v_eval) if math.isfinite(v_tail) and pairs else float("nan")
    by_arm: dict[str, list[float]] = {}
    for e in entries:
        if key in e:
            by_arm.setdefault(e["variant"], []).append(float(e[key]))
    v_within, df_within = _pooled(list(by_arm.values()))
    parts = [v for v in (v_ckpt, v_eval) if math.isfinite(v)]
    v_seed = (max(0.0, v_within - sum(parts)) if len(parts) == 2 and math.isfinite(v_within)
              else float("nan"))
    tails = [len(e["tail"]) for e in entries if "tail" in e]
    return {"key": key, "v_eval": v_eval, "df_eval": len(pairs), "v_checkpoint": v_ckpt,
            "v_checkpoint_observed": v_tail, "df_checkpoint": df_tail, "v_within": v_within,
            "df_within": df_within, "v_seed": v_seed,
            "seed_clamped": bool(math.isfinite(v_seed) and v_within < sum(parts)),
            "checkpoints_per_run": int(min(tails)) if tails and len(tails) == len(entries) else 1}


def run_variance(b: dict, checkpoints: int) -> float:
    """Variance of a run's score when it is the mean of `checkpoints` final checkpoints; with
    one, the measured within-arm variance itself."""
    if checkpoints == 1 or not math.isfinite(b["v_seed"]):
        return b["v_within"]
    return b["v_seed"] + (b["v_checkpoint"] + b["v_eval"]) / checkpoints


def power(delta: float, variance: float, seeds: int, comparisons: int,
          alpha: float = 0.05, paired: bool = False) -> float:
    """Power of the two-sided two-sample t-test (seeds a side) to detect `delta`; `paired`:
    of the one-sample t-test on `seeds` paired differences whose variance is `variance`.
    The noncentral t's tails are integrated over the chi-square of the variance estimate
    (scipy's `nct` is inaccurate at 1-2 degrees of freedom and far in its tails)."""
    df = seeds - 1 if paired else 2 * seeds - 2
    crit = stats.t.ppf(1 - alpha / comparisons / 2, df)
    ncp = delta / math.sqrt((1 if paired else 2) * variance / seeds)

    def rejected(v: float) -> float:  # P(|Z + ncp| > crit sqrt(v / df)) given V = v
        c = crit * math.sqrt(v / df)
        return (stats.norm.sf(c - ncp) + stats.norm.cdf(-c - ncp)) * stats.chi2.pdf(v, df)

    return float(min(1.0, integrate.quad(rejected, 0, math.inf, limit=200)[0]))


def min_difference(variance: float, seeds: int, comparisons: int, target: float = 0.8,
                   paired: bool = False) -> float:
    """The smallest difference resolved with `target` power; nan when undefined."""
    if seeds < 2 or not math.isfinite(variance) or variance <= 0:
        return float("nan")
    sd = math.sqrt(variance)
    return float(optimize.brentq(
        lambda d: power(d, variance, seeds, comparisons, paired=paired) - target,
        1e-9 * sd, 50 * sd))


def achieved(scores: dict[str, dict[int, float]], family: list[str], comparisons: int
             ) -> dict:
    """What the comparison's own run scores resolve with 80 % power: `scores` maps each arm
    to {seed: score}; unpaired from the pooled within-arm variance of the scores (amp and the
    family), paired from the pooled variance of the family's per-seed differences from amp,
    each at the family's median seed count."""
    arms = [a for a in ("amp", *family) if a in scores]
    v_scores, df_scores = _pooled([list(scores[a].values()) for a in arms])
    amp = scores.get("amp", {})
    diffs = [[v - amp[s] for s, v in scores[a].items() if s in amp] for a in family
             if a in scores]
    v_diff, df_diff = _pooled(diffs)
    n = int(np.median([len(scores[a]) for a in family if a in scores])) if diffs else 0
    pairs = int(np.median([len(d) for d in diffs])) if diffs else 0
    return {"v_scores": v_scores, "df_scores": df_scores, "v_diff": v_diff,
            "df_diff": df_diff, "seeds": n, "pairs": pairs,
            "unpaired_m": min_difference(v_scores, n, comparisons) if n else float("nan"),
            "paired_m": (min_difference(v_diff, pairs, comparisons, paired=True) if pairs
                         else float("nan"))}


def seeds_for(delta: float, variance: float, comparisons: int, target: float = 0.8,
              most: int = 200) -> int | None:
    """The fewest seeds a side that resolve `delta` with `target` power (None past `most`)."""
    if not math.isfinite(variance):
        return None
    return next((n for n in range(2, most + 1)
                 if power(delta, variance, n, comparisons) >= target), None)


def beside(results: list[dict], borrowed: list[dict], primary: str) -> str:
    """How the borrowed runs of an arm (same setting, not among its seeds) score beside the
    arm's own seeds: one sentence, '' without such runs."""
    out = []
    for r in borrowed:
        mine = [v for v in (run_value(e, primary) for e in results
                            if e["variant"] == r["variant"]) if v is not None]
        if not mine or primary not in r:
            continue
        tail = run_value(r, primary)
        where = ("below" if r[primary] < min(mine) else "above" if r[primary] > max(mine)
                 else "inside the range of")
        out.append(f"{r['variant']}-s{r['seed']} of {Path(r['run']).parent.parent} (the same "
                   f"setting, another seed) scores {r[primary]:.3f} m with its final policy"
                   + (f" ({tail:.3f} m, the mean of its {len(r['tail'])} final checkpoints)"
                      if "tail" in r else "")
                   + f": {where} {r['variant']}'s {len(mine)} seeds here ({min(mine):.3f}-"
                   f"{max(mine):.3f} m)" + (", so they understate its spread"
                                            if where != "inside the range of" else "") + ".")
    return " ".join(out)

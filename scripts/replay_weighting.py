"""Replay candidate adaptive-weighting rules on logged reward streams (issue 12, open loop).

    python scripts/replay_weighting.py RUN [RUN ...]

Each run's per-iteration mean rewards (reward/task, reward/style in metrics.jsonl) are fed to
each candidate rule; the table gives the share of iterations with alpha strictly inside the
bounds (by 0.01) and alpha at 25 / 50 / 100 % of the stream. Open loop: the logged rewards
did not respond to these alphas, so this screens candidates; the chosen rule is then checked
on real runs (scripts/alpha_report.py). Candidates:

- integrate-1-r: the superseded rule, a += 0.05 (L_S - L_G) / (L_S + L_G), L = 1 - clip(r, 0, 1)
  (EMA 0.9).
- gradnorm-first: a* = a0 L_S / (a0 L_S + (1 - a0) L_G) with L_k = r_k(first) / r_k(recent).
- running-baseline: the same a* with L_k = r_k(baseline, EMA 0.99) / r_k(recent, EMA 0.9):
  the library's `adaptive` rule (motionprior.amp.weighting.AdaptiveWeighting).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from motionprior.amp.weighting import AdaptiveWeighting


def integrate(stream: list[tuple[float, float]]) -> list[float]:
    a, lg, ls, out = 0.5, None, None, []
    for g, s in stream:
        ng, ns = 1 - min(max(g, 0), 1), 1 - min(max(s, 0), 1)
        lg = ng if lg is None else 0.9 * lg + 0.1 * ng
        ls = ns if ls is None else 0.9 * ls + 0.1 * ns
        a = min(max(a + 0.05 * (ls - lg) / (ls + lg + 1e-8), 0.1), 0.9)
        out.append(a)
    return out


def gradnorm_first(stream: list[tuple[float, float]]) -> list[float]:
    a, first, mg, ms, out = 0.5, stream[0], None, None, []
    for g, s in stream:
        mg = g if mg is None else 0.9 * mg + 0.1 * g
        ms = s if ms is None else 0.9 * ms + 0.1 * s
        lg, ls = first[0] / max(mg, 1e-6), first[1] / max(ms, 1e-6)
        target = 0.5 * ls / (0.5 * ls + 0.5 * lg)
        a = min(max(a + min(max(target - a, -0.05), 0.05), 0.1), 0.9)
        out.append(a)
    return out


def running_baseline(stream: list[tuple[float, float]]) -> list[float]:
    w, out = AdaptiveWeighting(1.0, 1.0), []
    for g, s in stream:
        w.update(g, s)
        out.append(w.alpha)
    return out


RULES = {"integrate-1-r": integrate, "gradnorm-first": gradnorm_first,
         "running-baseline": running_baseline}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path)
    a = p.parse_args()
    print("| stream | rule | alpha inside (0.1, 0.9) | alpha at 25 % | 50 % | end |")
    print("| --- | --- | --- | --- | --- | --- |")
    for run in a.runs:
        rows = [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines() if x]
        stream = [(r["reward/task"], r["reward/style"]) for r in rows]
        for name, rule in RULES.items():
            al = rule(stream)
            inside = sum(0.11 < x < 0.89 for x in al) / len(al)
            n = len(al)
            print(f"| {run} ({n} its) | {name} | {100 * inside:.0f} % | {al[n // 4]:.2f} | "
                  f"{al[n // 2]:.2f} | {al[-1]:.2f} |")


if __name__ == "__main__":
    main()
